"""``c2g bench``: speed benchmarks of the hand layer, the pipeline, PAP, the penetration metric and training.

Every item is timed as the median over repeats (after one warm-up call); every comparison is measured side by side
in the same process and reported as a ratio, with a check that both sides give the same values. Without shipped
weights the networks are randomly initialised with the ``cpu`` training preset's architecture (same cost as trained
ones); ``--quick`` runs each item once on tiny inputs and tiny networks (a smoke test, not a measurement).
"""

from __future__ import annotations

import dataclasses
import json
import logging
import platform
import re
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
import torch
import trimesh
import tyro

from c2g_core import allocator
from c2g_core.device import resolve_device
from c2g_core.geometry import load_object
from c2g_core.geometry.contact import compute_contact_map
from c2g_core.hand import HandModel, default_hand
from c2g_core.metrics import measure_penetration
from c2g_core.networks import ContactCVAE, GraspNet
from c2g_core.pipeline import (
    DEFAULT_CANDIDATES,
    EngineConfig,
    GraspEngine,
    SamplingConfig,
    load_engine,
    paper_pipeline,
)
from c2g_core.refine import RefineConfig
from c2g_core.refine.pool import resolve_processes
from c2g_core.structs import GraspSample, HandParams
from c2g_core.train.presets import CONTACT_MODELS, CONTACT_PRESETS, GRASP_MODELS, GRASP_PRESETS
from c2g_core.train.trainer import Trainer, resolve_amp

log = logging.getLogger(__name__)

ItemName = Literal["hand_layer", "slider_step", "generate", "ranking", "pap_batched", "penetration", "check_grasp",
                   "training"]  # fmt: skip
ALL_ITEMS: tuple[ItemName, ...] = ("hand_layer", "slider_step", "generate", "ranking", "pap_batched", "penetration",
                                   "check_grasp", "training")  # fmt: skip
VIEWER_BENCH = Path(__file__).resolve().parents[2] / "benchmarks" / "bench_viewer.py"
PARENTS = [-1, 0, 1, 2, 0, 4, 5, 0, 7, 8, 0, 10, 11, 0, 13, 14]


@dataclasses.dataclass(frozen=True)
class BenchConfig:
    """Speed benchmarks of the pipeline, the metrics and training (targets in docs/performance.md)."""

    out: Path = Path("out/bench")
    """Output folder for bench.json."""
    quick: bool = False
    """Run each item once on tiny inputs (smoke test; the numbers mean nothing)."""
    object: str = "mug"
    """Bundled object (or mesh file) for the pipeline items."""
    repeats: int = 5
    """Timed repeats of the fast items (slow ones use fewer; see bench.json)."""
    items: tuple[ItemName, ...] = ALL_ITEMS
    """Items to run."""
    threads: int | None = None
    """torch CPU threads (None: torch's default)."""
    steps: int = 200
    """PAP steps of the generate and pap_batched items (the paper: 200)."""
    ks: tuple[int, ...] = (1, 4, 16, 64)
    """Grasp counts K of the generate item."""
    pap_grasps: int = 16
    """Grasps of the pap_batched item."""
    refine: RefineConfig = RefineConfig()
    """Refinement of the generate and pap_batched items (PAP, `--steps` steps; e.g. `--refine.no-settle-stop`)."""
    engine: Annotated[EngineConfig, tyro.conf.arg(name="")] = EngineConfig()
    """Weights and hand (random cpu-preset networks when the weights are absent)."""


def time_calls(fn: Callable[[], Any], repeats: int, warmup: int = 1) -> list[float]:
    """Wall-clock seconds of ``repeats`` calls of ``fn`` after ``warmup`` untimed ones."""
    for _ in range(warmup):
        fn()
    out = []
    for _ in range(max(1, repeats)):
        t = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t)
    return out


def _stats(times: list[float]) -> dict[str, float]:
    return {"median_s": statistics.median(times), "min_s": min(times), "repeats": len(times)}


def synthetic_mano(seed: int = 0, num_verts: int = 778) -> dict[str, np.ndarray]:
    """Random MANO-layout arrays of the official shapes (778 vertices, 1538 faces, 16 joints), dense regressor."""
    rng = np.random.default_rng(seed)
    v = rng.normal(0, 0.03, (num_verts, 3))
    w = rng.random((num_verts, 16)) ** 4
    jr = np.zeros((16, num_verts))
    for j in range(16):
        jr[j, rng.choice(num_verts, 20, replace=False)] = 1 / 20
    return {
        "v_template": v, "f": rng.integers(0, num_verts, (1538, 3)).astype(np.int64),
        "weights": w / w.sum(1, keepdims=True), "J_regressor": jr, "J": jr @ v,
        "shapedirs": rng.normal(0, 1e-3, (num_verts, 3, 10)), "posedirs": rng.normal(0, 1e-3, (num_verts, 3, 135)),
        "hands_components": np.linalg.qr(rng.normal(size=(45, 45)))[0], "hands_mean": rng.normal(0, 0.2, 45),
        "kintree_table": np.array([[2**32 - 1 if p < 0 else p for p in PARENTS], list(range(16))], dtype=np.int64),
    }  # fmt: skip


# ---------------------------------------------------------------------------------------------- engine
def build_engine(cfg: BenchConfig) -> tuple[Any, str]:
    """The engine with shipped/given weights, else random networks (cpu preset; tiny ones for --quick)."""

    if not cfg.quick:
        try:
            return load_engine(cfg.engine), f"trained weights ({cfg.engine.checkpoint or 'shipped'})"
        except FileNotFoundError:
            pass
    preset = "smoke" if cfg.quick else "cpu"
    torch.manual_seed(0)
    hand = default_hand()
    engine = GraspEngine(hand, ContactCVAE(CONTACT_MODELS[preset]), GraspNet(GRASP_MODELS[preset], hand),
                         device=resolve_device(cfg.engine.device))  # fmt: skip
    return engine, f"random-init networks of the '{preset}' training preset (no trained weights found)"


# ---------------------------------------------------------------------------------------------- items
def bench_hand_layer(cfg: BenchConfig, **_: Any) -> dict:
    """Hand layer forward + backward at batch 256 vs smplx.MANO on the same synthetic MANO data."""

    batch, reps = (8, 1) if cfg.quick else (256, cfg.repeats * 2)
    d = synthetic_mano(0)
    ours = HandModel(d, flat_hand_mean=True)
    g = torch.Generator().manual_seed(0)
    inputs = [0.5 * torch.randn(batch, n, generator=g) for n in (3, 45, 10)]
    inputs.append(0.1 * torch.randn(batch, 3, generator=g))

    def step(forward: Callable[..., torch.Tensor]) -> Callable[[], torch.Tensor]:
        def run() -> torch.Tensor:
            xs = [x.clone().requires_grad_(True) for x in inputs]
            v = forward(*xs)
            v.square().sum().backward()
            return v.detach()

        return run

    ours_step = step(lambda go, hp, b, t: ours(go, hp, betas=b, transl=t).vertices)
    out: dict[str, Any] = {"batch": batch, "ours": _stats(time_calls(ours_step, reps))}
    hand = default_hand()
    out["ours_default_hand"] = {"num_verts": hand.num_verts,
                                **_stats(time_calls(step(lambda go, hp, b, t: hand(go, hp, transl=t).vertices), reps))}
    try:
        import smplx  # noqa: PLC0415  (optional dev dependency)
    except ImportError:
        out["note"] = "smplx is not installed (pip install smplx, a dev dependency): no comparison"
        return out
    with tempfile.TemporaryDirectory() as tmp:
        ref = smplx.MANO(model_path=tmp, data_struct=smplx.utils.Struct(**d), use_pca=False, flat_hand_mean=True,
                         batch_size=batch, is_rhand=True, dtype=torch.float32)  # fmt: skip
    ref_step = step(lambda go, hp, b, t: ref(global_orient=go, hand_pose=hp, betas=b, transl=t).vertices)
    # interleave the two sides so load changes hit both alike
    t_ours, t_ref = [], []
    for _ in range(reps):
        t_ref += time_calls(ref_step, 1, warmup=0)
        t_ours += time_calls(ours_step, 1, warmup=0)
    diff = float((ours_step() - ref_step()).abs().max())
    out.update(ours=_stats(t_ours), smplx=_stats(t_ref), ratio=statistics.median(t_ref) / statistics.median(t_ours),
               max_abs_diff_m=diff, target="ratio >= 1.5 with identical outputs")  # fmt: skip
    return out


def run_viewer_bench(cfg: BenchConfig) -> dict:
    """Run ``benchmarks/bench_viewer.py`` (event → scene updated, viser, no browser) in a subprocess; parse its
    medians. A subprocess keeps viser out of this process (c2g_core never imports it)."""
    if not VIEWER_BENCH.is_file():
        return {"note": f"{VIEWER_BENCH} not found (source checkout only): scene update not measured"}
    args = ["--engine", "tiny", "--repeats", "3", "--num-points", "256"] if cfg.quick else ["--engine", "auto"]
    cmd = [sys.executable, str(VIEWER_BENCH), *args, "--object", cfg.object]
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600, cwd=VIEWER_BENCH.parents[1],
                              check=False)  # fmt: skip
    except subprocess.TimeoutExpired:
        return {"note": "bench_viewer.py timed out"}
    if proc.returncode != 0:
        tail = (proc.stderr or proc.stdout).strip().splitlines()[-1:] or ["no output"]
        return {"note": f"bench_viewer.py failed ({proc.returncode}): {tail[0]}"}
    lines = [ln for ln in proc.stdout.strip().splitlines() if ln and ln[0].isascii() and not ln.startswith("(viser)")]
    out: dict[str, Any] = {"output": lines}
    for key, pattern in (("cold", r"cold .*?median ([0-9.]+) ms"), ("warm", r"warm .*?median ([0-9.]+) ms")):
        m = re.search(pattern, proc.stdout)
        if m:
            out[key] = {"median_s": float(m.group(1)) / 1e3}
    return out


def bench_slider_step(cfg: BenchConfig, engine: Any, obj: Any, **_: Any) -> dict:
    """Latent slider step: decode z → C′, GraspNet, hand forward (server side; scene update from the viewer bench)."""
    z = engine.sample_latents(2, seed=0)
    engine.decode_contact(obj, z[:1])  # per-object features cached, as in the viewer
    alphas = iter(np.linspace(0, 1, 10_000))

    def step() -> None:
        zi = engine.interpolate(z[0], z[1], np.array([next(alphas)]))
        engine.predict_grasp(obj, engine.decode_contact(obj, zi))

    times = time_calls(step, 1 if cfg.quick else cfg.repeats * 4)
    out: dict[str, Any] = {"core": _stats(times), "target": "event -> scene updated (viewer cold) <= 30 ms median"}
    viewer = run_viewer_bench(cfg)
    if "note" in viewer:
        out["note"] = viewer.pop("note")
    if viewer:
        out["viewer"] = viewer  # its own engine: shipped weights, else untrained paper-size networks
    return out


def bench_generate(cfg: BenchConfig, engine: Any, obj: Any, **_: Any) -> dict:
    """``synthesize`` of K grasps with the paper's pipeline (PAP, 200 steps, one hand made per grasp) from a warm
    engine; the cost per grasp as K grows. The ranked default makes ``candidates`` times as many hands."""
    ks, steps = ((1, 2), 2) if cfg.quick else (cfg.ks, cfg.steps)
    engine.synthesize(obj, k=1, seed=0, mode="pap", steps=2, candidates=1)  # warm: object cache, lazy imports
    out: dict[str, Any] = {"steps": steps, "target": "K = 16 <= 3 s median; per-grasp cost falls with K"}
    paper = SamplingConfig(candidates=1, prior="standard", refine=cfg.refine)
    for k in ks:
        reps = 1 if cfg.quick or k >= 64 else 3
        times = time_calls(lambda k=k: engine.synthesize(obj, paper, k=k, seed=1, mode="pap", steps=steps),
                           reps, warmup=0)  # fmt: skip
        out[f"K={k}"] = {**_stats(times), "per_grasp_s": statistics.median(times) / k,
                         "per_step_s": statistics.median(times) / max(1, steps)}
    n = resolve_processes(None)
    if 16 in ks and n > 1 and resolve_processes(cfg.refine.processes) == 1:  # the commands' setting, side by side
        split = dataclasses.replace(paper, refine=dataclasses.replace(cfg.refine, processes=None))
        engine.synthesize(obj, split, k=16, seed=1, mode="pap", steps=2)  # warm: start the helpers
        times = time_calls(lambda: engine.synthesize(obj, split, k=16, seed=1, mode="pap", steps=steps), 3, warmup=0)
        out["K=16, processes"] = {**_stats(times), "processes": n, "speedup": out["K=16"]["median_s"] /
                                  statistics.median(times)}  # fmt: skip
        engine.close()
    return out


def bench_ranking(cfg: BenchConfig, engine: Any, obj: Any, **_: Any) -> dict:
    """``synthesize`` of 8 grasps three ways, side by side from a warm engine: the paper's pipeline (one hand per
    grasp), the default number of candidates per grasp (:data:`~c2g_core.pipeline.DEFAULT_CANDIDATES`) ranked by
    the proxy (penetration volume and grip loss, no simulation), and the same ranked in simulation
    (:data:`~c2g_core.pipeline.DEFAULT_RANK_RUNS` pybullet runs per candidate, the mug's decomposition cached; the
    default where pybullet is installed). The ratios are each against the paper's pipeline."""
    k, m, steps = (1, 2, 2) if cfg.quick else (8, DEFAULT_CANDIDATES, cfg.steps)
    reps = 1 if cfg.quick else 2
    ways = {"paper": (1, paper_pipeline(SamplingConfig())), "ranked": (m, SamplingConfig(rank_by="proxy")),
            "sim_ranked": (m, SamplingConfig(rank_by="simulation"))}  # fmt: skip
    engine.synthesize(obj, ways["sim_ranked"][1], k=1, seed=0, steps=2, candidates=2)  # warm: decomposition cache
    out: dict[str, Any] = {"k": k, "candidates": m, "rank_runs": SamplingConfig().rank_runs, "steps": steps}
    for name, (cands, scfg) in ways.items():
        rank_s: list[float] = []

        def call(scfg: SamplingConfig = scfg, cands: int = cands, rank_s: list[float] = rank_s) -> None:
            rank_s.append(engine.synthesize(obj, scfg, k=k, seed=1, steps=steps, candidates=cands).timings_s.get(
                "rank_s", 0.0))  # fmt: skip

        times = time_calls(call, reps, warmup=0)
        out[name] = {**_stats(times), "rank_s": statistics.median(rank_s)}
    for name in ("ranked", "sim_ranked"):
        out[f"{name}_vs_paper"] = out[name]["median_s"] / out["paper"]["median_s"]
    out["note"] = (f"time against the paper's pipeline: ranked {out['ranked_vs_paper']:.2f}×, ranked in simulation "
                   f"{out['sim_ranked_vs_paper']:.2f}× (K = {k}, M = {m})")  # fmt: skip
    return out


def bench_pap_batched(cfg: BenchConfig, engine: Any, obj: Any, **_: Any) -> dict:
    """PAP on 16 grasps batched against the same 16 one after another with batch size 1 (the official code's way);
    and the batch on torch's threads instead of one (``--refine.cpu-threads``), and with the neighbour lists (both
    the defaults until 2026-12-25), and split over processes (``split``: ``--refine.processes``, one per core and
    at least 2; ``cpu_s`` counts the calling process only), to show what each buys. Interleaved repeats; ratios of
    the medians."""
    k, steps = (2, 2) if cfg.quick else (cfg.pap_grasps, cfg.steps)
    contact = engine.decode_contact(obj, engine.sample_latents(k, seed=2))
    pred = engine.predict_grasp(obj, contact)
    base = dataclasses.replace(cfg.refine, mode="pap", steps=steps)
    ways = {"batched": base, "torch_threads": dataclasses.replace(base, cpu_threads=None),
            "lists": dataclasses.replace(base, neighbour_lists=True),
            "split": dataclasses.replace(base, processes=max(2, resolve_processes(None)))}  # fmt: skip

    def one(i: int) -> HandParams:
        p = pred.params
        sub = HandParams(p.global_orient[i : i + 1], p.hand_pose[i : i + 1], p.transl[i : i + 1])
        return engine.refine(obj, contact[i : i + 1], sub, record=False, cfg=base).params

    def serial() -> HandParams:
        done = [one(i) for i in range(k)]
        return HandParams(*(torch.cat([getattr(x, n) for x in done]) for n in ("global_orient", "hand_pose", "transl")))

    engine.refine(obj, contact, pred.params, record=False, cfg=base)  # warm
    engine.refine(obj, contact, pred.params, record=False, cfg=ways["split"])  # warm: start the helpers
    times: dict[str, list[float]] = {name: [] for name in [*ways, "serial"]}
    cpu: dict[str, list[float]] = {name: [] for name in ways}  # CPU time of the process, all threads
    out: dict[str, HandParams] = {}
    for _ in range(1 if cfg.quick else 3):
        for name, way in ways.items():
            t, c = time.perf_counter(), time.process_time()
            out[name] = engine.refine(obj, contact, pred.params, record=False, cfg=way).params
            times[name].append(time.perf_counter() - t)
            cpu[name].append(time.process_time() - c)
        t = time.perf_counter()
        out["serial"] = serial()
        times["serial"].append(time.perf_counter() - t)
    med = {name: statistics.median(v) for name, v in times.items()}

    def diff(a: str, b: str) -> float:
        return max(float((getattr(out[a], n) - getattr(out[b], n)).abs().max())
                   for n in ("global_orient", "hand_pose", "transl"))  # fmt: skip

    return {"grasps": k, "steps": steps, **{name: _stats(v) for name, v in times.items()},
            "cpu_s": {name: statistics.median(v) for name, v in cpu.items()},
            "ratio": med["serial"] / med["batched"], "one_thread_speedup": med["torch_threads"] / med["batched"],
            "lists_speedup": med["batched"] / med["lists"], "max_abs_param_diff": diff("batched", "serial"),
            "threads_max_abs_param_diff": diff("batched", "torch_threads"),
            "lists_max_abs_param_diff": diff("batched", "lists"), "processes": ways["split"].processes,
            "split_speedup": med["batched"] / med["split"], "split_ratio": med["serial"] / med["split"],
            "split_max_abs_param_diff": diff("batched", "split"),
            "target": "ratio >= 6, same results"}  # fmt: skip


def _penetrating_hands(engine: Any, obj: Any, k: int) -> np.ndarray:
    """K default-pose hands whose vertex centroid sits 1 cm inside the surface at K surface points."""

    rng = np.random.default_rng(0)
    idx = rng.choice(len(obj.points), k, replace=False)
    target = obj.points[idx] - 0.01 * obj.normals[idx]
    orient = rng.normal(0, 1.0, (k, 3)).astype(np.float32)
    zero = HandParams.from_numpy(orient, np.zeros((k, 45)), np.zeros((k, 3)))
    centre = engine.hand_vertices(zero).mean(axis=1)
    return engine.hand_vertices(HandParams.from_numpy(orient, np.zeros((k, 45)), target - centre))


def bench_penetration(cfg: BenchConfig, engine: Any, obj: Any, **_: Any) -> dict:
    """Penetration volume + depth vs the straightforward trimesh computation (voxelize + contains + closest point)."""


    k = 2 if cfg.quick else 16
    verts = _penetrating_hands(engine, obj, k)
    faces = engine.hand.faces.numpy()
    obj_mesh = trimesh.Trimesh(obj.vertices, obj.faces, process=False)

    def reference() -> tuple[np.ndarray, np.ndarray]:
        points = obj_mesh.voxelized(0.005).points  # shell voxel centres, rebuilt per call as the peer code does
        vol, depth = np.zeros(k), np.zeros(k)
        for i in range(k):
            hand_mesh = trimesh.Trimesh(verts[i], faces, process=False)
            vol[i] = hand_mesh.contains(points).sum() * 0.5**3
            inside = obj_mesh.contains(verts[i])
            if inside.any():
                _, dist, _ = trimesh.proximity.closest_point(obj_mesh, verts[i][inside])
                depth[i] = dist.max() * 100.0
        return vol, depth

    results: dict[str, Any] = {}
    t_ref, t_ours = [], []
    reps = 1 if cfg.quick else cfg.repeats
    measure_penetration(obj, verts, faces)  # voxelisation cached per object, as in an evaluation
    for i in range(reps):  # the slow reference once, ours `reps` times, interleaved
        if i == 0:
            t_ref += time_calls(lambda: results.__setitem__("ref", reference()), 1, warmup=0)
        t_ours += time_calls(lambda: results.__setitem__("ours", measure_penetration(obj, verts, faces)), 1, 0)
    ref_vol, ref_depth = results["ref"]
    pen = results["ours"]
    return {
        "grasps": k, "reference": _stats(t_ref), "ours": _stats(t_ours),
        "ratio": statistics.median(t_ref) / statistics.median(t_ours),
        "max_vol_diff_voxels": float(np.abs(pen.vol_cm3 - ref_vol).max() / 0.5**3),
        "max_depth_diff_cm": float(np.abs(pen.depth_cm - ref_depth).max()),
        "mean_vol_cm3": float(ref_vol.mean()), "mean_depth_cm": float(ref_depth.mean()),
        "target": "ratio >= 5, volume within one voxel",
    }  # fmt: skip


def bench_check_grasp(cfg: BenchConfig, engine: Any, obj: Any, **_: Any) -> dict:
    """The viewer's "Check grasp" on one GraspNet hand: penetration, contact, the paper's single simulation and the
    robust test; the first call with an empty V-HACD cache (a new object), then with the decompositions cached
    (every later check of the object). Also the simulations alone: one single run against one robust test (8
    perturbed runs) of the same grasp."""
    import tempfile  # noqa: PLC0415

    from c2g_core.metrics import SimConfig, check_grasps, simulation_displacements  # noqa: PLC0415
    from c2g_core.metrics.robust import PerturbConfig, prepare_variants, robust_displacements  # noqa: PLC0415

    hand = engine.predict_grasp(obj, engine.decode_contact(obj, engine.sample_latents(1, seed=3))).vertices
    faces = engine.hand.faces.numpy()
    repeats = 1 if cfg.quick else cfg.repeats
    with tempfile.TemporaryDirectory() as cache:
        sim = SimConfig(cache_dir=cache)
        cold = time_calls(lambda: check_grasps(obj, hand, faces, sim=sim), 1, warmup=0)
        warm = time_calls(lambda: check_grasps(obj, hand, faces, sim=sim), repeats, 0)
        single_check = time_calls(lambda: check_grasps(obj, hand, faces, sim=sim, robust=None), repeats, 0)
        variants = prepare_variants(obj, sim, PerturbConfig())
        one = time_calls(lambda: simulation_displacements(variants[0], hand, faces, sim), repeats, 0)
        rob = time_calls(lambda: robust_displacements(obj, hand, faces, sim, variants=variants), repeats, 0)
        full = PerturbConfig(early_stop_runs=0)
        rob_full = time_calls(lambda: robust_displacements(obj, hand, faces, sim, full, variants=variants), repeats, 0)
        made = int(robust_displacements(obj, hand, faces, sim, variants=variants).runs_made[0])
    return {"cold_vhacd": _stats(cold), "cached_vhacd": _stats(warm), "single_run_check": _stats(single_check),
            "single_run_sim": _stats(one), "robust_sim": _stats(rob), "robust_runs_made": made,
            "robust_sim_no_early_stop": _stats(rob_full),
            "robust_over_single": statistics.median(rob) / statistics.median(one),
            "robust_no_early_stop_over_single": statistics.median(rob_full) / statistics.median(one),
            "target": "robust_over_single <= 8"}  # fmt: skip


def _train_batch(obj: Any, batch: int, num_points: int) -> Any:

    hand = default_hand()
    g = torch.Generator().manual_seed(0)
    pts = torch.as_tensor(np.array(obj.points[:num_points]))[None].expand(batch, -1, -1).contiguous()
    nrm = torch.as_tensor(np.array(obj.normals[:num_points]))[None].expand(batch, -1, -1).contiguous()
    go, hp = 0.5 * torch.randn(batch, 3, generator=g), 0.2 * torch.randn(batch, 45, generator=g)
    tr = 0.05 * torch.randn(batch, 3, generator=g)
    with torch.no_grad():
        hv = hand(go, hand.hand_pose_from_full(hp), transl=tr).vertices

    with torch.no_grad():
        contact = compute_contact_map(pts, hv)
    return GraspSample(pts, nrm, contact, go, hp, tr, hv)


def bench_training(cfg: BenchConfig, obj: Any, **_: Any) -> dict:
    """Training throughput (samples/s) of ContactCVAE and GraspNet at batch 32 (cpu preset; GPU when present).

    On the CPU each network is timed in float32 and with bf16 autocast side by side; the preset's ``amp="auto"``
    picks the one the hardware runs natively (``amp_auto``)."""

    preset = "smoke" if cfg.quick else "cpu"
    devices = ["cpu"] + (["cuda"] if torch.cuda.is_available() and not cfg.quick else [])
    out: dict[str, Any] = {"preset": preset}
    with tempfile.TemporaryDirectory() as tmp:
        for device in devices:
            nets = (("ContactCVAE", CONTACT_PRESETS, ContactCVAE),
                    ("GraspNet", GRASP_PRESETS, lambda c: GraspNet(c, default_hand())))  # fmt: skip
            for name, presets, build in nets:
                run_cfg = presets[preset][1]
                auto = resolve_amp(run_cfg.trainer.amp, torch.device(device))
                for amp in ("none", "bf16") if device == "cpu" and not cfg.quick else (auto,):
                    tcfg = dataclasses.replace(run_cfg.trainer, device=device, batch_size=4 if cfg.quick else 32,
                                               amp=amp)  # fmt: skip
                    one = dataclasses.replace(run_cfg, trainer=tcfg, out=Path(tmp) / name)
                    torch.manual_seed(0)
                    empty = torch.utils.data.TensorDataset(torch.zeros(0, 1))  # train_step only: no data is read
                    trainer = Trainer(one, build(one.model), train_set=empty)
                    batch = _train_batch(obj, tcfg.batch_size, tcfg.num_points or len(obj.points))
                    times = _time_train_steps(trainer, batch, device, 1 if cfg.quick or amp != auto else 3)
                    out[f"{name}/{device}/{amp}"] = {
                        **_stats(times), "batch": tcfg.batch_size, "num_points": tcfg.num_points,
                        "samples_per_s": tcfg.batch_size / statistics.median(times), "amp_auto": amp == auto,
                    }  # fmt: skip
            out[f"GraspNet_mixed/{device}"] = _bench_mixed_step(cfg, obj, preset, device, Path(tmp))
    return out


def _time_train_steps(trainer: Trainer, batch: Any, device: str, reps: int) -> list[float]:
    """Wall times of ``reps`` optimiser steps on one fixed batch (after the warm-up of ``time_calls``)."""

    def step() -> None:
        trainer.train_step(batch)
        if device == "cuda":
            torch.cuda.synchronize()

    return time_calls(step, reps)


def _bench_mixed_step(cfg: BenchConfig, obj: Any, preset: str, device: str, tmp: Path) -> dict:
    """A GraspNet step as the full-split run takes it: a ContactCVAE (cpu preset, fresh weights) reconstructs the
    maps of the preset's share of rows (``recon_prob``) before the step (data loading excluded)."""
    run_cfg = GRASP_PRESETS[preset][1]
    amp = resolve_amp(run_cfg.trainer.amp, torch.device(device))
    tcfg = dataclasses.replace(run_cfg.trainer, device=device, batch_size=4 if cfg.quick else 32, amp=amp)
    one = dataclasses.replace(run_cfg, trainer=tcfg, out=tmp / "GraspNet_mixed")
    torch.manual_seed(0)
    contact_model = ContactCVAE(CONTACT_PRESETS[preset][1].model)
    empty = torch.utils.data.TensorDataset(torch.zeros(0, 1))
    trainer = Trainer(one, GraspNet(one.model, default_hand()), train_set=empty, contact_model=contact_model)
    batch = _train_batch(obj, tcfg.batch_size, tcfg.num_points or len(obj.points))
    times = _time_train_steps(trainer, batch, device, 1 if cfg.quick else 5)
    return {**_stats(times), "batch": tcfg.batch_size, "amp": amp, "recon_prob": one.recon_prob,
            "samples_per_s": tcfg.batch_size / statistics.median(times)}  # fmt: skip


ITEMS: dict[str, Callable[..., dict]] = {
    "hand_layer": bench_hand_layer, "slider_step": bench_slider_step, "generate": bench_generate,
    "ranking": bench_ranking, "pap_batched": bench_pap_batched, "penetration": bench_penetration,
    "check_grasp": bench_check_grasp, "training": bench_training,
}  # fmt: skip


def summary_lines(report: dict) -> list[str]:
    """A plain-text table: item, median, ratio."""
    lines = [f"{'item':<34}{'median':>12}{'ratio':>9}  note"]
    for item, res in report["items"].items():
        flat = [(k, v) for k, v in res.items()] + [(f"{k}/{k2}", v2) for k, v in res.items() if isinstance(v, dict)
                                                      for k2, v2 in v.items()]  # fmt: skip
        for key, val in flat:
            if isinstance(val, dict) and "median_s" in val:
                lines.append(f"{item + '/' + key:<34}{val['median_s'] * 1e3:>10.1f}ms{'':>9}")
        if "ratio" in res:
            lines.append(f"{item + ' (ratio)':<34}{'':>12}{res['ratio']:>8.2f}×  {res.get('target', '')}")
        if "note" in res:
            lines.append(f"{item:<34}{'':>21}  {res['note']}")
    return lines


def run_bench(cfg: BenchConfig) -> dict:
    """Run the items and write bench.json; returns the report."""

    if cfg.threads:
        torch.set_num_threads(cfg.threads)
    t0 = time.perf_counter()
    engine, weights = build_engine(cfg)
    obj = load_object(cfg.object, num_points=256 if cfg.quick else 2048)
    report: dict[str, Any] = {
        "meta": {"quick": cfg.quick, "weights": weights, "object": obj.name, "torch": torch.__version__,
                 "threads": torch.get_num_threads(), "machine": platform.processor() or platform.machine(),
                 "device": torch.cuda.get_device_name(engine.device) if engine.device.type == "cuda" else "cpu",
                 "malloc": allocator.describe(),
                 "note": "wall-clock medians on a shared machine; other processes' load affects them, ratios less so",
                 "config": {"steps": cfg.steps, "ks": list(cfg.ks), "pap_grasps": cfg.pap_grasps,
                            "repeats": cfg.repeats}},
        "items": {},
    }  # fmt: skip
    for name in cfg.items:
        t = time.perf_counter()
        log.info("bench: %s", name)
        report["items"][name] = ITEMS[name](cfg, engine=engine, obj=obj)
        report["items"][name]["item_wall_s"] = time.perf_counter() - t
    engine.close()
    report["meta"]["total_wall_s"] = time.perf_counter() - t0
    cfg.out.mkdir(parents=True, exist_ok=True)
    (cfg.out / "bench.json").write_text(json.dumps(report, indent=1))
    return report


def main(cfg: Annotated[BenchConfig, tyro.conf.arg(name="")]) -> None:
    """Run the speed benchmarks (hand layer vs smplx, slider step, generate K = 1…64, PAP batched vs serial,
    penetration vs trimesh, the viewer's grasp check, training throughput) and write DIR/bench.json; prints a table
    of medians and ratios."""
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    report = run_bench(cfg)
    log.info("%s", "\n".join(summary_lines(report)))
    log.info("wrote %s", cfg.out / "bench.json")


if __name__ == "__main__":
    tyro.cli(main)
