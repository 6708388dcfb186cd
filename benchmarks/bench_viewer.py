"""Server-side latency of the "A → B" slider: event → decode + GraspNet + hand → scene handles updated.

Usage: ``python benchmarks/bench_viewer.py [--engine auto|pretrained|paper|tiny] [--repeats 30] [--num-points 2048]``

``auto`` uses the shipped weights when they exist and otherwise untrained networks of the paper's size (same cost).
Reports the median of ``repeats`` slider moves, cold (nothing cached: the full pipeline) and warm (the stop was
pre-computed by the session's idle worker), plus the machine load. No browser is connected.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def make_engine(kind: str):
    from c2g_core.hand import default_hand  # noqa: PLC0415
    from c2g_core.networks import ContactCVAE, ContactCVAEConfig, GraspNet, GraspNetConfig  # noqa: PLC0415
    from c2g_core.pipeline import GraspEngine  # noqa: PLC0415

    if kind in ("auto", "pretrained"):
        try:
            return GraspEngine.from_pretrained(), "pretrained"
        except FileNotFoundError:
            if kind == "pretrained":
                raise
    if kind == "tiny":
        from tests.viz.conftest import tiny_engine  # noqa: PLC0415

        return tiny_engine(), "tiny (untrained, test-size)"
    torch.manual_seed(0)
    hand = default_hand()
    engine = GraspEngine(hand, ContactCVAE(ContactCVAEConfig()), GraspNet(GraspNetConfig(), hand))
    return engine, "paper-size (untrained)"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--engine", default="auto", choices=("auto", "pretrained", "paper", "tiny"))
    ap.add_argument("--repeats", type=int, default=30)
    ap.add_argument("--num-points", type=int, default=2048)
    ap.add_argument("--object", default="mug")
    args = ap.parse_args()

    import viser  # noqa: PLC0415

    from c2g_core.geometry import load_object  # noqa: PLC0415
    from c2g_viz.panels import PanelDefaults  # noqa: PLC0415
    from c2g_viz.session import ALPHA_STOPS, ClientSession, SessionConfig  # noqa: PLC0415

    engine, label = make_engine(args.engine)
    obj = load_object(args.object, num_points=args.num_points)
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    session = ClientSession(engine, server, obj, PanelDefaults((obj.name,), obj.name), SessionConfig(prefetch=False))
    rng = np.random.default_rng(0)
    stops = rng.permutation(np.arange(1, ALPHA_STOPS + 1))[: args.repeats] / ALPHA_STOPS

    def one(alpha: float) -> float:
        t = time.perf_counter()
        session.panel.gui_alpha.value = float(alpha)  # the slider event: callback -> latest-value worker
        session.worker.wait()
        return (time.perf_counter() - t) * 1e3

    for a in stops[:3]:  # warm-up (threads, allocator)
        one(a)
    session.cache.clear()
    cold = [one(a) for a in stops]  # every stop new: decode + GraspNet + hand + update
    warm = [one(a) for a in stops]  # all cached now: lookup + update
    # where the cold time goes
    z = engine.interpolate(session.z_a, session.z_b, np.array([0.37]))
    t = time.perf_counter()
    for _ in range(args.repeats // 3 or 1):
        c = engine.decode_contact(obj, z)
    t_dec = (time.perf_counter() - t) * 1e3 / (args.repeats // 3 or 1)
    t = time.perf_counter()
    for _ in range(args.repeats // 3 or 1):
        engine.predict_grasp(obj, c)
    t_net = (time.perf_counter() - t) * 1e3 / (args.repeats // 3 or 1)
    session.close()
    server.stop()
    load = os.getloadavg()
    print(f"engine: {label}; object {obj.name}, N = {len(obj.points)} points, hand V = {engine.hand.num_verts}")
    print(f"cpu: {os.cpu_count()} cores, torch threads {torch.get_num_threads()}, "
          f"load average {load[0]:.2f} / {load[1]:.2f} / {load[2]:.2f}")  # fmt: skip
    print(f"slider event -> scene updated, cold (decode + GraspNet + hand + update): median "
          f"{statistics.median(cold):.1f} ms (min {min(cold):.1f}, max {max(cold):.1f}, n={len(cold)})")  # fmt: skip
    print(f"  of which decode_contact {t_dec:.1f} ms, predict_grasp (GraspNet + hand) {t_net:.1f} ms")
    print(f"slider event -> scene updated, warm (pre-computed stop): median {statistics.median(warm):.2f} ms "
          f"(max {max(warm):.2f})")  # fmt: skip
    print("target: <= 30 ms")


if __name__ == "__main__":
    main()
