"""Build everything a ``c2g train`` run needs from its config and train."""

from __future__ import annotations

import logging
from pathlib import Path

import torch
from torch import nn
from torch.utils.data import Dataset

from c2g_core.checkpoint import check_hand, load_checkpoint, load_model, load_weights_into, to_plain
from c2g_core.errors import UserInputError
from c2g_core.hand import default_hand, load_mano
from c2g_core.hand.model import HandModel
from c2g_core.networks.contact_cvae import ContactCVAE
from c2g_core.networks.graspnet import GraspNet
from c2g_core.networks.param2mesh import Param2Mesh
from c2g_core.train.config import AnyTrainConfig, ContactTrainConfig, GraspTrainConfig, Param2MeshTrainConfig
from c2g_core.train.synthetic import SyntheticGraspDataset
from c2g_core.train.trainer import Trainer, TrainResult

logger = logging.getLogger(__name__)


def make_hand(cfg: AnyTrainConfig) -> HandModel:
    """The run's hand model: the given MANO file, or the embedded default hand."""
    if cfg.hand is None:
        return default_hand()
    return load_mano(cfg.hand, flat_hand_mean=cfg.flat_hand_mean)


def build_network(cfg: AnyTrainConfig, hand: HandModel) -> nn.Module:
    """An untrained network for the run's config type."""
    if isinstance(cfg, ContactTrainConfig):
        return ContactCVAE(cfg.model)
    if isinstance(cfg, GraspTrainConfig):
        return GraspNet(cfg.model, hand)
    if isinstance(cfg, Param2MeshTrainConfig):
        return Param2Mesh(cfg.model, hand)
    raise TypeError(f"unknown run config {type(cfg).__name__}")


def _check_inputs(cfg: AnyTrainConfig) -> None:
    """Fail before any work when a weights file the run reads is missing."""
    given = {"--init-weights": cfg.init_weights}
    if isinstance(cfg, GraspTrainConfig):
        given["--contact-checkpoint"] = cfg.contact_checkpoint
    for option, path in given.items():
        if path is not None and not Path(path).is_file():
            raise UserInputError(
                f"{option} '{path}': no such file; the shipped weights are in assets/checkpoints/, a run's own in "
                f"its --out folder (model.safetensors)"
            )


def init_from(model: nn.Module, cfg: AnyTrainConfig, hand: HandModel) -> None:
    """Load ``cfg.init_weights`` into ``model`` (fine-tuning); the file must hold the same network and architecture."""
    path = cfg.init_weights
    assert path is not None
    state = load_checkpoint(path)
    have = state.metadata.get("model_class")
    if have != type(model).__name__:
        raise UserInputError(
            f"--init-weights '{path}' holds a {have}, but this run trains a {type(model).__name__}: "
            f"pass that network's weights (assets/checkpoints/ has one file per network)"
        )
    if have in ("GraspNet", "Param2Mesh"):
        check_hand(Path(path), state.metadata.get("hand"), hand)
    ours, theirs = model.state_dict(), state.model_state
    differ = sorted(k for k in ours.keys() ^ theirs.keys()) + sorted(
        k for k in ours.keys() & theirs.keys() if ours[k].shape != theirs[k].shape
    )
    if differ:
        raise UserInputError(
            f"--init-weights '{path}' holds another {have} architecture ({len(differ)} tensors differ, e.g. "
            f"{differ[0]}): use the preset it was trained with (its config is in the .yaml beside it)"
        )
    load_weights_into(model, state)
    changed = _changed_fields(state.config.get("model", {}), to_plain(cfg.model))
    logger.info("initialised %s from %s (fine-tuning); changed: %s", have, path, ", ".join(changed) or "nothing")
    if any(not name.startswith("weights.") for name in changed):
        logger.warning("fine-tuning with model settings other than those of the weights: %s", ", ".join(changed))


def _changed_fields(theirs: dict, ours: dict, prefix: str = "") -> list[str]:
    """Dotted names of the config fields that differ (fields the file's config lacks are new settings, left out)."""
    out = []
    for key in sorted(theirs.keys() & ours.keys()):
        a, b = theirs[key], ours[key]
        if isinstance(a, dict) and isinstance(b, dict):
            out += _changed_fields(a, b, f"{prefix}{key}.")
        elif a != b:
            out.append(f"{prefix}{key} {a} -> {b}")
    return out


def build_datasets(cfg: AnyTrainConfig, hand: HandModel) -> tuple[Dataset, Dataset | None]:
    """Training and validation sets: C2G-Synth under ``cfg.data``, or the built-in synthetic set."""
    if cfg.data is None:
        s = cfg.synthetic
        logger.warning("no --data given: training on %d built-in synthetic samples (smoke data)", s.num_train)
        train = SyntheticGraspDataset(hand, s.num_train, s.num_points, s.objects, s.seed)
        val = SyntheticGraspDataset(hand, s.num_val, s.num_points, s.objects, s.seed + 1) if s.num_val else None
        return train, val
    from c2g_core.data.datasets import C2GSynthDataset
    from c2g_core.data.formats import DatasetNotFoundError

    n = cfg.trainer.num_points or 2048
    train_set = C2GSynthDataset("train", root=cfg.data, hand=hand, num_points=n, seed=cfg.trainer.seed,
                                min_hold_rate=cfg.min_hold_rate)  # fmt: skip
    try:
        val_set: Dataset | None = C2GSynthDataset("val", root=cfg.data, hand=hand, num_points=n,
                                                  seed=cfg.trainer.seed, min_hold_rate=cfg.min_hold_rate)  # fmt: skip
    except DatasetNotFoundError as err:
        logger.warning("%s: training without validation", err)
        val_set = None
    return train_set, val_set


def train(
    cfg: AnyTrainConfig, train_set: Dataset | None = None, val_set: Dataset | None = None
) -> TrainResult:
    """Train the network of ``cfg`` (datasets built from the config unless given)."""
    _check_inputs(cfg)
    hand = make_hand(cfg)
    torch.manual_seed(cfg.trainer.seed)  # the initial weights are part of the run's reproducibility
    model = build_network(cfg, hand)
    if cfg.init_weights is not None:
        init_from(model, cfg, hand)
    if train_set is None:
        train_set, val_set = build_datasets(cfg, hand)
    contact_model = None
    if isinstance(cfg, GraspTrainConfig) and cfg.contact_checkpoint is not None:
        contact_model = load_model(cfg.contact_checkpoint)
        if not isinstance(contact_model, ContactCVAE):
            raise UserInputError(
                f"--contact-checkpoint '{cfg.contact_checkpoint}' holds a {type(contact_model).__name__}, not a "
                "ContactCVAE: pass the contact network's weights (assets/checkpoints/contact_cvae.safetensors)"
            )
    elif isinstance(cfg, GraspTrainConfig) and cfg.recon_prob > 0:
        logger.warning("no --contact-checkpoint: GraspNet trains on GT contact maps only")
    return Trainer(cfg, model, train_set, val_set, contact_model=contact_model).train()
