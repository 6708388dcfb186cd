"""Where one training step spends its time: samples per second and the functions with the most time.

    python benchmarks/profile_train.py --net graspnet --amp none

Builds the network of the ``--preset`` (default cpu) with fresh weights, times ``Trainer.train_step`` on one fixed
batch of 32 mug grasps (as ``c2g bench --items training``), then profiles three steps. Not part of ``c2g bench``:
this is for finding the next thing to optimise.
"""

from __future__ import annotations

import argparse
import cProfile
import dataclasses
import io
import pstats
import statistics
import tempfile
import time
from pathlib import Path

import torch

from c2g_core.allocator import keep_freed_memory
from c2g_core.geometry import load_object
from c2g_core.hand import default_hand
from c2g_core.networks.contact_cvae import ContactCVAE
from c2g_core.networks.graspnet import GraspNet
from c2g_core.scripts.bench import _train_batch
from c2g_core.train.presets import CONTACT_PRESETS, GRASP_PRESETS
from c2g_core.train.trainer import Trainer


def main() -> None:
    keep_freed_memory()  # as the c2g commands do (C2G_MALLOC=default: glibc's own settings)
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--net", choices=("graspnet", "contact_cvae"), default="graspnet")
    ap.add_argument("--preset", default="cpu", help="training preset (default: cpu)")
    ap.add_argument("--amp", choices=("none", "bf16", "auto"), default="auto", help="autocast (default: auto)")
    ap.add_argument("--batch", type=int, default=32, help="batch size (default: 32)")
    ap.add_argument("--top", type=int, default=15, help="functions to list (default: 15)")
    args = ap.parse_args()
    presets, build = ((GRASP_PRESETS, lambda c: GraspNet(c, default_hand())) if args.net == "graspnet"
                      else (CONTACT_PRESETS, ContactCVAE))  # fmt: skip
    run_cfg = presets[args.preset][1]
    tcfg = dataclasses.replace(run_cfg.trainer, device="cpu", batch_size=args.batch, amp=args.amp)
    obj = load_object("mug")
    with tempfile.TemporaryDirectory() as tmp:
        run_cfg = dataclasses.replace(run_cfg, trainer=tcfg, out=Path(tmp) / args.net)
        torch.manual_seed(0)
        trainer = Trainer(run_cfg, build(run_cfg.model), train_set=torch.utils.data.TensorDataset(torch.zeros(0, 1)))
        batch = _train_batch(obj, args.batch, tcfg.num_points or len(obj.points))
        trainer.train_step(batch)  # warm
        times = []
        for _ in range(3):
            t = time.perf_counter()
            trainer.train_step(batch)
            times.append(time.perf_counter() - t)
        step = statistics.median(times)
        print(f"{args.net}, preset {args.preset}, amp {args.amp}: {1e3 * step:.0f} ms per step, "
              f"{args.batch / step:.1f} samples/s")  # fmt: skip
        prof = cProfile.Profile()
        prof.runcall(lambda: [trainer.train_step(batch) for _ in range(3)])
        out = io.StringIO()
        pstats.Stats(prof, stream=out).sort_stats("cumulative").print_stats(args.top)
        print(out.getvalue())


if __name__ == "__main__":
    main()
