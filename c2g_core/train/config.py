"""Run configurations of ``c2g train`` (one per network) and the trainer's settings."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Literal

from c2g_core.data.store import SplitBar
from c2g_core.device import DeviceSpec
from c2g_core.networks.contact_cvae import ContactCVAEConfig
from c2g_core.networks.graspnet import GraspNetConfig
from c2g_core.networks.param2mesh import Param2MeshConfig
from c2g_core.train.augment import AugmentConfig
from c2g_core.train.synthetic import SyntheticDataConfig


@dataclasses.dataclass(frozen=True)
class TrainerConfig:
    """Optimisation, logging and checkpointing settings."""

    batch_size: int = 32
    """Global batch size (split evenly over DDP ranks)."""
    lr: float = 1e-4
    """Adam learning rate (the peak rate under a schedule)."""
    lr_schedule: Literal["constant", "cosine"] = "constant"
    """'constant' (the paper), or 'cosine': linear warm-up over --trainer.warmup-steps, then cosine decay to a
    rate of --trainer.min-lr-ratio × lr at the last step (of --trainer.max-steps, or of --trainer.epochs)."""
    warmup_steps: int = 0
    """Linear warm-up steps of the cosine schedule."""
    min_lr_ratio: float = 0.05
    """Final learning rate of the cosine schedule, as a fraction of `lr`."""
    kl_factor_start: float = 1.0
    """Factor on the model's KL weight at the start of the `kl_ramp` (1 with `kl_factor_end` 1: the paper)."""
    kl_factor_end: float = 1.0
    """Factor on the model's KL weight from the end of the `kl_ramp` on; e.g. start 0, end 1 is a KL warm-up,
    start 1, end 10 pulls the posterior back to the prior late in training."""
    kl_ramp: tuple[float, float] = (0.0, 1.0)
    """Fractions of the run (of --trainer.max-steps, or of --trainer.epochs) over which the KL factor goes linearly
    from --trainer.kl-factor-start to --trainer.kl-factor-end."""
    weight_decay: float = 0.0
    """Adam weight decay (the paper: none; the official code: 5e-4)."""
    epochs: int = 130
    """Epochs to train (the paper: 130)."""
    max_steps: int | None = None
    """Stop after this many optimiser steps in total (overrides epochs when reached first)."""
    max_minutes: float | None = None
    """Also stop once this run has trained this long (wall time, minutes; validation and checkpoints count): it ends
    as at the step budget (final validation, checkpoint, model.safetensors), and --resume continues it. The learning
    rate and KL schedules still follow the step budget. For time-boxed runs and comparisons at equal wall time."""
    num_points: int | None = 2048
    """Randomly subsample every cloud to this many points per step (None: use the dataset's points)."""
    augment: AugmentConfig = AugmentConfig()
    """Random rigid augmentation of training batches."""
    amp: Literal["none", "bf16", "auto"] = "none"
    """Autocast the networks to bfloat16 (hand layer, geometry and losses stay float32). 'auto': bf16 where the
    hardware computes it natively (a CUDA GPU with bf16, a CPU that oneDNN runs bf16 on), float32 elsewhere, where
    emulated bf16 is much slower than float32 (docs/performance.md)."""
    device: DeviceSpec = "auto"
    """Where to train; auto picks CUDA (the LOCAL_RANK GPU under torchrun) when available."""
    threads: int | None = None
    """torch CPU threads (None: torch's default)."""
    seed: int = 0
    """Seed of data order, augmentation and sampling; runs and resumes are reproducible."""
    num_workers: int = 0
    """DataLoader worker processes."""
    val_every: int = 1000
    """Validate every this many steps (and at the end)."""
    val_max_batches: int | None = 20
    """Validate on at most this many batches (None: the whole validation set)."""
    checkpoint_every: int = 1000
    """Write a checkpoint every this many steps (and at the end)."""
    checkpoint_minutes: float = 10.0
    """Also write one when this many minutes passed since the last (bounds the work lost to a crash)."""
    keep_checkpoints: int = 3
    """Keep only the newest this many step checkpoints."""
    grad_clip: float | None = None
    """Clip the global gradient norm to this value (None: no clipping)."""
    progress: bool = True
    """Show a tqdm progress bar (rank 0 only)."""

    def __post_init__(self) -> None:
        a, b = self.kl_ramp
        if not 0.0 <= a <= b <= 1.0:
            raise ValueError(f"--trainer.kl-ramp must be two fractions 0 <= from <= to <= 1, got {self.kl_ramp}")
        if self.kl_factor_start < 0 or self.kl_factor_end < 0:
            raise ValueError("--trainer.kl-factor-start and --trainer.kl-factor-end must be >= 0")
        if self.max_minutes is not None and not self.max_minutes > 0:
            raise ValueError(f"--trainer.max-minutes must be positive, got {self.max_minutes}")


@dataclasses.dataclass(frozen=True)
class RunConfig:
    """Fields shared by every ``c2g train`` run."""

    out: Path = Path("runs/train")
    """Run folder: checkpoints/, train_log.csv, val_log.csv, curves.png, config.yaml and the final model."""
    data: Path | None = None
    """Root of the C2G-Synth dataset (None: a small built-in synthetic set, for smoke runs)."""
    min_hold_rate: SplitBar = "split"
    """Train and validate only on C2G-Synth grasps whose robust hold rates (gravity −z and palm-out) are at least
    this, plus those of shards that were not re-judged; None uses every grasp; `split` (default) each split's
    grasp-set bar (val 0.75; train every grasp until its robust top-up is done, see docs/robust_test.md)."""
    resume: bool = False
    """Continue from the newest checkpoint in `out/checkpoints` (without it, an existing run is an error)."""
    init_weights: Path | None = None
    """Fine-tune: start the network from these weights (a `.safetensors` of the same network and architecture,
    e.g. assets/checkpoints/contact_cvae.safetensors) with a fresh optimiser and schedule. A resumed run continues
    from its own checkpoint instead."""
    hand: Path | None = None
    """Hand model file (MANO pkl or converted npz); None: the embedded default hand."""
    flat_hand_mean: bool = True
    """Whether the given MANO file is used with a flat mean pose (only for `hand`)."""
    trainer: TrainerConfig = TrainerConfig()
    """Optimisation, logging and checkpointing."""
    synthetic: SyntheticDataConfig = SyntheticDataConfig()
    """The synthetic data used when `data` is None."""


@dataclasses.dataclass(frozen=True)
class ContactTrainConfig(RunConfig):
    """Train the ContactCVAE (stage 1)."""

    model: ContactCVAEConfig = ContactCVAEConfig()
    """The network."""


@dataclasses.dataclass(frozen=True)
class GraspTrainConfig(RunConfig):
    """Train GraspNet (stage 2) on a per-sample mix of GT and ContactCVAE-reconstructed contact maps."""

    model: GraspNetConfig = GraspNetConfig()
    """The network."""
    contact_checkpoint: Path | None = None
    """A trained ContactCVAE checkpoint for the reconstructed maps (None: GT maps only)."""
    recon_prob: float = 0.5
    """Probability that a sample's input map is the ContactCVAE reconstruction instead of the GT map."""
    recon_use_mean: bool = False
    """Reconstruct from the posterior mean instead of a posterior sample."""
    thin_prob: float = 0.0
    """Probability that a sample's input map (GT or reconstructed) is thinned to a random share of its contact
    points, those of highest contact, with the GT hand still the target (not in the paper; off by default). A GT
    map thinned to the size of a prior sample loses half the hold of GraspNet's hands; a short fine-tune with 0.5
    made the hands hold back and hold less (docs/model_card.md)."""
    thin_share: tuple[float, float] = (0.2, 1.0)
    """Range of the share of a map's points at or above 0.5 that thinning keeps, drawn uniformly per sample."""

    def __post_init__(self) -> None:
        if not 0.0 <= self.thin_prob <= 1.0:
            raise ValueError(f"--thin-prob must be a probability in [0, 1], got {self.thin_prob}")
        lo, hi = self.thin_share
        if not 0.0 < lo <= hi <= 1.0:
            raise ValueError(f"--thin-share must be two shares 0 < low <= high <= 1, got {self.thin_share}")


@dataclasses.dataclass(frozen=True)
class Param2MeshTrainConfig(RunConfig):
    """Train the Param2Mesh baseline (a CVAE over hand parameters)."""

    model: Param2MeshConfig = Param2MeshConfig()
    """The network."""


AnyTrainConfig = ContactTrainConfig | GraspTrainConfig | Param2MeshTrainConfig
