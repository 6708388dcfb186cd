"""The trainer: owns the optimiser, data order, augmentation, logging, checkpoints, resume and DDP.

A model only exposes ``loss_dict(batch)``, ``loss_weights()``, ``metrics_dict(batch)`` and ``param_groups()``.
Every step is seeded from ``(seed, step, rank)``, and the data order from ``(seed, epoch)``, so a resumed run
continues exactly as an uninterrupted one would (same parameters, bit for bit, on the same machine).
"""

from __future__ import annotations

import csv
import logging
import math
import os
import time
from collections.abc import Sequence
from contextlib import nullcontext
from pathlib import Path
from typing import NamedTuple

import torch
from torch import Tensor, nn
from torch.utils.data import DataLoader, Dataset, default_collate

from c2g_core import checkpoint as ckpt
from c2g_core.atomic import write_atomic
from c2g_core.device import resolve_device
from c2g_core.losses.total import total_loss
from c2g_core.structs import GraspSample
from c2g_core.train.augment import augment_batch, thin_contact, wrist_position
from c2g_core.train.config import AnyTrainConfig, GraspTrainConfig, TrainerConfig

logger = logging.getLogger(__name__)


class TrainResult(NamedTuple):
    """What a finished run produced."""

    step: int
    checkpoint: Path | None
    """The last step checkpoint (with optimiser state)."""
    model_path: Path | None
    """The exported network (fp32, no optimiser state): `out/model.safetensors`."""
    skipped_steps: int


class _LossModule(nn.Module):
    """Routes ``forward`` to ``loss_dict`` so DDP's gradient hooks see the call."""

    def __init__(self, model: nn.Module) -> None:
        super().__init__()
        self.model = model

    def forward(self, batch: GraspSample) -> dict[str, Tensor]:
        return self.model.loss_dict(batch)


def dist_info() -> tuple[int, int, int]:
    """``(rank, local_rank, world_size)``; initialises the process group under torchrun (gloo on CPU)."""
    world = int(os.environ.get("WORLD_SIZE", "1"))
    if world <= 1:
        return 0, 0, 1
    if not torch.distributed.is_initialized():
        backend = "nccl" if torch.cuda.is_available() else "gloo"
        torch.distributed.init_process_group(backend=backend)
    return torch.distributed.get_rank(), int(os.environ.get("LOCAL_RANK", "0")), world


def epoch_batches(n: int, batch_size: int, epoch: int, seed: int, rank: int = 0, world: int = 1) -> list[list[int]]:
    """This rank's index batches of one epoch (a seeded permutation, full batches only)."""
    if batch_size % world:
        raise ValueError(f"batch size {batch_size} is not divisible by the {world} ranks")
    num = n // batch_size
    if num == 0:
        raise ValueError(f"the training set has {n} samples, fewer than one batch of {batch_size}")
    perm = torch.randperm(n, generator=torch.Generator().manual_seed(seed * 100_003 + epoch)).tolist()
    per = batch_size // world
    return [perm[i * batch_size + rank * per : i * batch_size + (rank + 1) * per] for i in range(num)]


def learning_rate(step: int, total: int, cfg: TrainerConfig) -> float:
    """Learning rate of optimiser step ``step`` (0-based) of ``total``; a pure function, so resuming needs no state."""
    if cfg.lr_schedule == "constant":
        return cfg.lr
    if step < cfg.warmup_steps:
        return cfg.lr * (step + 1) / cfg.warmup_steps
    span = max(1, total - 1 - cfg.warmup_steps)
    t = min(1.0, (step - cfg.warmup_steps) / span)
    return cfg.lr * (cfg.min_lr_ratio + (1.0 - cfg.min_lr_ratio) * 0.5 * (1.0 + math.cos(math.pi * t)))


def kl_factor(step: int, total: int, cfg: TrainerConfig) -> float:
    """Factor on the KL weight at optimiser step ``step`` (0-based) of ``total``: ``kl_factor_start`` until the
    ``kl_ramp`` begins, linear to ``kl_factor_end`` over it, then constant. A pure function, like the learning rate."""
    a, b = cfg.kl_ramp
    t = step / max(1, total - 1)
    u = (1.0 if t >= a else 0.0) if b <= a else min(1.0, max(0.0, (t - a) / (b - a)))
    return cfg.kl_factor_start + (cfg.kl_factor_end - cfg.kl_factor_start) * u


def scaled_weights(weights: dict[str, float], factor: float) -> dict[str, float]:
    """``weights`` with the ``kl`` entry (when there is one) multiplied by ``factor``."""
    return {k: w * factor if k == "kl" else w for k, w in weights.items()}


def subsample_points(batch: GraspSample, num_points: int | None, generator: torch.Generator) -> GraspSample:
    """Pick ``num_points`` random points per cloud (points, normals and contact together)."""
    b, n = batch.contact.shape
    if num_points is None or num_points >= n:
        return batch
    idx = torch.rand(b, n, generator=generator).argsort(dim=1)[:, :num_points].to(batch.points.device)
    take = lambda x: torch.gather(x, 1, idx[..., None].expand(-1, -1, x.shape[-1]))  # noqa: E731
    return batch._replace(points=take(batch.points), normals=take(batch.normals), contact=batch.contact.gather(1, idx))


def resolve_amp(amp: str, device: torch.device) -> str:
    """'bf16' or 'none': what ``TrainerConfig.amp`` means on ``device`` ('auto' asks the hardware)."""
    if amp != "auto":
        return amp
    if device.type == "cuda":
        return "bf16" if torch.cuda.is_bf16_supported() else "none"
    return "bf16" if device.type == "cpu" and torch.ops.mkldnn._is_mkldnn_bf16_supported() else "none"


def to_device(batch: GraspSample, device: torch.device) -> GraspSample:
    """Move a collated batch to ``device`` as float32."""
    return GraspSample(*(torch.as_tensor(x).to(device=device, dtype=torch.float32) for x in batch))


class Trainer:
    """Train one network; see the module docstring."""

    def __init__(
        self,
        cfg: AnyTrainConfig,
        model: nn.Module,
        train_set: Dataset,
        val_set: Dataset | None = None,
        contact_model: nn.Module | None = None,
    ) -> None:
        self.cfg = cfg
        self.tcfg = cfg.trainer
        self.rank, local_rank, self.world = dist_info()
        if self.tcfg.threads:
            torch.set_num_threads(self.tcfg.threads)
        self.device = resolve_device(self.tcfg.device, index=local_rank)
        use_cuda = self.device.type == "cuda"
        self.model = model.to(self.device)
        self.train_set, self.val_set = train_set, val_set
        self.contact_model = contact_model.to(self.device).eval() if contact_model is not None else None
        self.optimizer = torch.optim.Adam(model.param_groups(), lr=self.tcfg.lr, weight_decay=self.tcfg.weight_decay)
        self.wrapped: nn.Module = _LossModule(self.model)
        if self.world > 1:
            ids = [self.device.index] if use_cuda else None
            self.wrapped = nn.parallel.DistributedDataParallel(self.wrapped, device_ids=ids)
        hand = getattr(model, "hand", None)
        if hand is None:
            from c2g_core.hand import default_hand

            hand = default_hand()
        self.wrist = wrist_position(hand).to(self.device)
        self.out = Path(cfg.out)
        self.ckpt_dir = self.out / "checkpoints"
        self.step = 0
        self.skipped = 0

    # ------------------------------------------------------------------ helpers
    @property
    def is_main(self) -> bool:
        return self.rank == 0

    def _autocast(self):
        if resolve_amp(self.tcfg.amp, self.device) == "bf16":
            return torch.autocast(device_type=self.device.type, dtype=torch.bfloat16)
        return nullcontext()

    def _loader(self, dataset: Dataset, batches: Sequence[Sequence[int]]) -> DataLoader:
        return DataLoader(dataset, batch_sampler=batches, num_workers=self.tcfg.num_workers, collate_fn=default_collate)

    def _barrier(self) -> None:
        if self.world > 1:
            torch.distributed.barrier()

    def _mix_contact(self, batch: GraspSample, gen: torch.Generator) -> GraspSample:
        cfg = self.cfg
        if self.contact_model is None or not isinstance(cfg, GraspTrainConfig) or cfg.recon_prob <= 0:
            return batch
        rows = torch.nonzero(torch.rand(batch.contact.shape[0], generator=gen) < cfg.recon_prob)[:, 0].to(self.device)
        if rows.numel() == 0:
            return batch
        # Only the picked rows are reconstructed (the model is in eval mode, so a row's map does not depend on the
        # rest of the batch): at the default recon_prob of 0.5 this halves the step's largest cost after GraspNet.
        with torch.no_grad(), self._autocast():
            rec = self.contact_model.reconstruct(
                batch.points[rows], batch.contact[rows], use_mean=cfg.recon_use_mean
            ).float()
        return batch._replace(contact=batch.contact.index_copy(0, rows, rec.to(batch.contact.dtype)))

    def _thin_contact(self, batch: GraspSample, gen: torch.Generator) -> GraspSample:
        cfg = self.cfg
        if not isinstance(cfg, GraspTrainConfig) or cfg.thin_prob <= 0:
            return batch
        b = batch.contact.shape[0]
        rows = torch.rand(b, generator=gen) < cfg.thin_prob
        lo, hi = cfg.thin_share
        share = lo + (hi - lo) * torch.rand(b, generator=gen)
        thinned = thin_contact(batch.contact, share.to(batch.contact.device))
        return batch._replace(contact=torch.where(rows.to(batch.contact.device)[:, None], thinned, batch.contact))

    def _save(self, epoch: int) -> Path | None:
        if not self.is_main:
            return None
        path = ckpt.save_checkpoint(
            self.ckpt_dir / ckpt.checkpoint_name(self.step), self.model, self.cfg, self.optimizer, self.step, epoch
        )
        for old in ckpt.list_checkpoints(self.ckpt_dir)[: -max(1, self.tcfg.keep_checkpoints)]:
            old.unlink(missing_ok=True)
            ckpt.yaml_path(old).unlink(missing_ok=True)
        return path

    def _resume(self) -> None:
        latest = ckpt.latest_checkpoint(self.ckpt_dir)
        if not self.cfg.resume:
            if latest is not None:
                raise FileExistsError(f"'{self.out}' already holds checkpoints; pass --resume or choose another --out")
            return
        if latest is None:
            logger.info("no checkpoint in %s; starting at step 0", self.ckpt_dir)
            return
        state = ckpt.load_checkpoint(latest, self.device)
        self.model.load_state_dict(state.model_state)
        if state.optimizer_state is not None:
            self.optimizer.load_state_dict(state.optimizer_state)
        self.step = state.step
        logger.info("resumed from %s at step %d", latest, self.step)
        if self.is_main:
            for name in ("train_log.csv", "val_log.csv"):
                _truncate_csv(self.out / name, self.step)

    # ------------------------------------------------------------------ one step
    def train_step(
        self, batch: GraspSample, lr: float | None = None, kl_scale: float = 1.0
    ) -> tuple[dict[str, float], str | None]:
        """One seeded optimiser step on a collated batch at learning rate ``lr`` (None: the configured one), with
        the model's KL weight times ``kl_scale``; returns the logged terms and a skip reason (or None)."""
        tc = self.tcfg
        for group in self.optimizer.param_groups:
            group["lr"] = tc.lr if lr is None else lr
        gen = torch.Generator().manual_seed(tc.seed * 1_000_003 + self.step)
        torch.manual_seed(tc.seed * 1_000_003 + self.step * 7919 + self.rank)
        batch = to_device(batch, self.device)
        batch = subsample_points(batch, tc.num_points, gen)
        batch = augment_batch(batch, self.wrist, tc.augment, gen)
        batch = self._mix_contact(batch, gen)
        batch = self._thin_contact(batch, gen)
        self.model.train()
        saved = [b.detach().clone() for b in self.model.buffers()]  # BN statistics, restored if the step is skipped
        with self._autocast():
            terms = self.wrapped(batch)
        loss, logs = total_loss(terms, scaled_weights(self.model.loss_weights(), kl_scale))
        reason = None
        bad_terms = [k for k, v in logs.items() if not bool(torch.isfinite(v))]
        self.optimizer.zero_grad(set_to_none=True)
        if bad_terms and self.world == 1:
            reason = f"non-finite loss terms {bad_terms}"
        else:
            loss.backward()
            params = [p for p in self.model.parameters() if p.grad is not None]
            norm = torch.nn.utils.clip_grad_norm_(params, tc.grad_clip if tc.grad_clip else math.inf)
            ok = torch.tensor([0.0 if bad_terms or not bool(torch.isfinite(norm)) else 1.0], device=self.device)
            if self.world > 1:
                torch.distributed.all_reduce(ok, op=torch.distributed.ReduceOp.MIN)
            if ok.item() < 1.0:
                reason = f"non-finite loss terms {bad_terms}" if bad_terms else "non-finite gradients"
                self.optimizer.zero_grad(set_to_none=True)
            else:
                self.optimizer.step()
        if reason is not None:
            with torch.no_grad():
                for b, old in zip(self.model.buffers(), saved):
                    b.copy_(old)
        out = {k: float(v) for k, v in logs.items()}
        return out, reason

    # ------------------------------------------------------------------ validation
    @torch.no_grad()
    def validate(self) -> dict[str, float]:
        """Average loss terms and metrics over (part of) the validation set, without augmentation."""
        if self.val_set is None or len(self.val_set) == 0:
            return {}
        self.model.eval()
        bs = max(1, min(self.tcfg.batch_size, len(self.val_set)))
        idx = list(range(len(self.val_set)))
        batches = [idx[i : i + bs] for i in range(0, len(idx), bs)][: self.tcfg.val_max_batches or None]
        sums: dict[str, float] = {}
        count = 0
        for i, raw in enumerate(self._loader(self.val_set, batches)):
            gen = torch.Generator().manual_seed(12345 + i)
            torch.manual_seed(12345 + i)
            batch = subsample_points(to_device(raw, self.device), self.tcfg.num_points, gen)
            with self._autocast():
                terms = self.model.loss_dict(batch)
                metrics = self.model.metrics_dict(batch)
            _, logs = total_loss(terms, self.model.loss_weights())
            b = batch.points.shape[0]
            for k, v in logs.items():
                sums[f"val/{k}"] = sums.get(f"val/{k}", 0.0) + float(v) * b
            for k, v in metrics.items():
                sums[f"val/{k}"] = sums.get(f"val/{k}", 0.0) + float(v.float().sum())
            count += b
        self.model.train()
        return {k: v / count for k, v in sums.items()}

    # ------------------------------------------------------------------ loop
    def train(self) -> TrainResult:
        """Run (or resume) training until ``epochs`` or ``max_steps``; checkpoint, log and export the model."""
        from tqdm import tqdm

        tc = self.tcfg
        if self.is_main:
            self.out.mkdir(parents=True, exist_ok=True)
        self._barrier()
        self._resume()
        if self.is_main:
            (self.out / "config.yaml").write_text(ckpt.config_to_yaml(self.cfg))
        per_epoch = len(epoch_batches(len(self.train_set), tc.batch_size, 0, tc.seed, self.rank, self.world))
        total = per_epoch * tc.epochs
        if tc.max_steps is not None:
            total = min(total, tc.max_steps)
        train_log = _CsvLog(self.out / "train_log.csv") if self.is_main else None
        val_log = _CsvLog(self.out / "val_log.csv") if self.is_main else None
        bar = tqdm(total=total, initial=self.step, disable=not (tc.progress and self.is_main), unit="step")
        last_ckpt: Path | None = None
        last_save_t = started = time.monotonic()
        deadline = math.inf if tc.max_minutes is None else started + 60 * tc.max_minutes
        epoch = self.step // per_epoch
        try:
            while self.step < total and not self._out_of_time(deadline):
                epoch = self.step // per_epoch
                batches = epoch_batches(len(self.train_set), tc.batch_size, epoch, tc.seed, self.rank, self.world)
                for raw in self._loader(self.train_set, batches[self.step % per_epoch :]):
                    if self.step >= total or self._out_of_time(deadline):
                        break
                    t0 = time.perf_counter()
                    lr, klf = learning_rate(self.step, total, tc), kl_factor(self.step, total, tc)
                    logs, reason = self.train_step(raw, lr, klf)
                    dt = time.perf_counter() - t0
                    if reason is not None:
                        self.skipped += 1
                        logger.warning("step %d skipped: %s", self.step, reason)
                    self.step += 1
                    sps = tc.batch_size / max(dt, 1e-9)
                    if train_log is not None:
                        train_log.write({"step": self.step, "epoch": epoch, **logs, "lr": lr, "kl_factor": klf,
                                         "samples_per_s": round(sps, 2), "step_s": round(dt, 4),
                                         "skipped": reason or ""})  # fmt: skip
                    bar.update(1)
                    bar.set_postfix(loss=f"{logs['total']:.4g}", sps=f"{sps:.1f}")
                    if self.step % tc.val_every == 0 and self.step < total:
                        self._validate_and_log(val_log, epoch)
                    timed = time.monotonic() - last_save_t > 60 * tc.checkpoint_minutes
                    if (self.step % tc.checkpoint_every == 0 or timed) and self.step < total:
                        last_ckpt = self._save(self.step // per_epoch) or last_ckpt
                        last_save_t = time.monotonic()
                        if self.is_main:
                            plot_curves(self.out)
        except KeyboardInterrupt:
            if self.is_main and self.step > 0:
                logger.warning("interrupted; writing a checkpoint at step %d", self.step)
                self._save(self.step // per_epoch)
            raise
        finally:
            bar.close()
        if self.step < total:
            logger.info("stopped at step %d of %d: --trainer.max-minutes %g reached", self.step, total, tc.max_minutes)
        self._validate_and_log(val_log, epoch)
        last_ckpt = self._save(self.step // per_epoch) or last_ckpt
        model_path = None
        if self.is_main:
            model_path = ckpt.save_checkpoint(self.out / "model.safetensors", self.model, self.cfg, None, self.step,
                                              self.step // per_epoch)  # fmt: skip
            plot_curves(self.out)
        self._barrier()
        return TrainResult(step=self.step, checkpoint=last_ckpt, model_path=model_path, skipped_steps=self.skipped)

    def _out_of_time(self, deadline: float) -> bool:
        """Whether the wall-time budget is spent (decided together by every rank, so they stop at the same step)."""
        if math.isinf(deadline):
            return False
        late = time.monotonic() >= deadline
        if self.world > 1:
            flag = torch.tensor([1.0 if late else 0.0], device=self.device)
            torch.distributed.all_reduce(flag, op=torch.distributed.ReduceOp.MAX)
            late = bool(flag.item())
        return late

    def _validate_and_log(self, val_log: _CsvLog | None, epoch: int) -> None:
        if self.is_main:
            metrics = self.validate()
            if metrics and val_log is not None:
                val_log.write({"step": self.step, "epoch": epoch, **metrics})
                logger.info("step %d validation: %s", self.step, {k: round(v, 4) for k, v in metrics.items()})
        self._barrier()


# ---------------------------------------------------------------------- logs and curves
class _CsvLog:
    """Append-only CSV whose header grows if new columns appear (the file is rewritten then)."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.fields: list[str] = []
        if path.is_file():
            with path.open(newline="") as f:
                self.fields = list(csv.DictReader(f).fieldnames or [])

    def write(self, row: dict) -> None:
        new = [k for k in row if k not in self.fields]
        if new:
            rows = _read_csv(self.path)
            self.fields += new
            with self.path.open("w", newline="") as f:
                w = csv.DictWriter(f, fieldnames=self.fields)
                w.writeheader()
                w.writerows(rows)
        with self.path.open("a", newline="") as f:
            csv.DictWriter(f, fieldnames=self.fields).writerow(row)


def _read_csv(path: Path) -> list[dict]:
    if not path.is_file():
        return []
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


def _truncate_csv(path: Path, step: int) -> None:
    """Drop rows logged after ``step`` (work lost by an interruption is redone, not double-counted)."""
    if not path.is_file():
        return
    with path.open(newline="") as f:
        reader = csv.DictReader(f)
        fields = list(reader.fieldnames or [])
        rows = [r for r in reader if int(r["step"]) <= step]
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=fields)
        w.writeheader()
        w.writerows(rows)


def plot_curves(out: Path) -> Path | None:
    """Plot the logged train terms (log scale) and validation metrics to ``out/curves.png`` (matplotlib, Agg)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    train, val = _read_csv(out / "train_log.csv"), _read_csv(out / "val_log.csv")
    skip = {"step", "epoch", "lr", "kl_factor", "skipped", "step_s", "samples_per_s"}
    panels = [(title, rows, [k for k in (rows[0] if rows else {}) if k not in skip])
              for title, rows in (("train", train), ("validation", val))]  # fmt: skip
    panels = [p for p in panels if p[2]]
    if not panels:
        return None
    fig, axes = plt.subplots(1, len(panels), figsize=(7 * len(panels), 4.5), squeeze=False)
    for ax, (title, rows, keys) in zip(axes.flat, panels):
        for key in keys:
            pts = [(int(r["step"]), float(r[key])) for r in rows if r.get(key) not in (None, "")]
            pts = [(x, y) for x, y in pts if math.isfinite(y)]
            if not pts:
                continue
            xs, ys = zip(*pts)
            k = max(1, len(ys) // 50)  # moving average over ~2 % of the run
            smooth = [sum(ys[max(0, i - k + 1) : i + 1]) / len(ys[max(0, i - k + 1) : i + 1]) for i in range(len(ys))]
            ax.plot(xs, smooth, lw=1.2, label=key, marker="o" if len(xs) < 20 else None, ms=3)
        if title == "train":
            ax.set_yscale("log")
        ax.set_title(title)
        ax.set_xlabel("step")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.subplots_adjust(left=0.07, right=0.98, bottom=0.12, top=0.92, wspace=0.2)
    path = write_atomic(out / "curves.png", lambda p: fig.savefig(p, dpi=80, format="png"))
    plt.close(fig)
    return path
