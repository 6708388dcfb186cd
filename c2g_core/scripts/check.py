"""`c2g check`: judge any grasp set of one object with every metric of the evaluation."""

from __future__ import annotations

import dataclasses
import json
import logging
import time
from pathlib import Path
from typing import Annotated, Literal

import numpy as np
import tyro

from c2g_core.atomic import write_text_atomic
from c2g_core.errors import UserInputError
from c2g_core.metrics.robust import DEFAULT_MIN_HOLD_RATE

log = logging.getLogger(__name__)

HAND_MESH_SUFFIXES = (".ply", ".obj", ".stl", ".off")
"""Hand mesh files read from a `--grasps` folder."""
_UNITS = {"m": 1.0, "cm": 0.01, "mm": 0.001}


class GraspInputError(UserInputError):
    """Raised when a grasp file or folder cannot be read as a grasp set."""


@dataclasses.dataclass(frozen=True)
class CheckConfig:
    """Judge the grasps of one object: penetration, contact, the paper's simulation and the robust one."""

    object: Path
    """The object mesh, in the frame of the grasps (as `c2g generate` and `c2g data export` write them)."""
    grasps: Path
    """The grasps: an npz with `hand_verts` (K, V, 3) and `hand_faces` (F, 3) (what `c2g generate` writes), or
    a folder of hand meshes (.ply .obj .stl .off), one hand per file, read in name order."""
    out: Path | None = None
    """Write the per-grasp figures and the set's rates to this JSON file."""
    units: Literal["m", "cm", "mm"] = "m"
    """Units of the object and the hands (the same frame); results are in metres, cm and cm³."""
    perturb_seed: int = 0
    """Seed of the perturbation set of the robust test; the default gives the same output every time."""
    runs: int = 8
    """Perturbed simulations per grasp (start pose, decomposition, hand mesh, solver iterations)."""
    min_hold_rate: float = DEFAULT_MIN_HOLD_RATE
    """A grasp holds robustly when at least this share of its perturbed simulations keeps SD below 2 cm."""
    robust: bool = True
    """Run the perturbed simulations (hold_rate, E-GSR, R-GSR); off runs only the paper's single simulation."""
    workers: int = 2
    """Simulation processes."""
    progress: bool = True
    """Show progress bars."""


def read_grasps(path: Path, scale: float = 1.0) -> list[tuple[np.ndarray, np.ndarray]]:
    """The hands of a grasp file or folder as `(vertices (V, 3) metres, faces (F, 3))` pairs.

    Raises:
        GraspInputError: When the file or folder is missing, unreadable or holds no hand.
    """
    path = Path(path)
    if not path.exists():
        raise GraspInputError(f"{path}: no such file or folder; pass the grasps.npz of `c2g generate` or a folder "
                              "of hand meshes")  # fmt: skip
    if path.is_dir():
        files = sorted(p for p in path.iterdir() if p.suffix.lower() in HAND_MESH_SUFFIXES)
        if not files:
            raise GraspInputError(f"{path}: the folder holds no hand mesh ({' '.join(HAND_MESH_SUFFIXES)})")
        import trimesh  # noqa: PLC0415

        hands = []
        for f in files:
            try:
                mesh = trimesh.load(f, force="mesh", process=False)
            except Exception as err:
                raise GraspInputError(f"{f}: not a readable mesh ({type(err).__name__}: {err})") from err
            hands.append((np.asarray(mesh.vertices, dtype=np.float64), np.asarray(mesh.faces, dtype=np.int64)))
    else:
        try:
            with np.load(path, allow_pickle=False) as z:
                verts, faces = np.asarray(z["hand_verts"], dtype=np.float64), np.asarray(z["hand_faces"])
        except KeyError as err:
            raise GraspInputError(f"{path}: no {err} array; a grasp file holds hand_verts (K, V, 3) and "
                                  "hand_faces (F, 3)") from err  # fmt: skip
        except Exception as err:
            raise GraspInputError(f"{path}: not a readable npz file ({type(err).__name__}: {err})") from err
        if verts.ndim == 2:
            verts = verts[None]
        if verts.ndim != 3 or verts.shape[-1] != 3 or faces.ndim != 2 or faces.shape[-1] != 3:
            raise GraspInputError(f"{path}: hand_verts must be (K, V, 3) and hand_faces (F, 3), got "
                                  f"{verts.shape} and {faces.shape}")  # fmt: skip
        hands = [(v, faces.astype(np.int64)) for v in verts]
    for i, (v, f) in enumerate(hands):
        if not len(v) or not len(f):
            raise GraspInputError(f"{path}: hand {i} has no vertices or no faces")
        if not np.isfinite(v).all():
            raise GraspInputError(f"{path}: hand {i} has {int((~np.isfinite(v)).any(axis=1).sum())} non-finite "
                                  "vertices")  # fmt: skip
        if f.min() < 0 or f.max() >= len(v):
            raise GraspInputError(f"{path}: hand {i} has face indices outside its {len(v)} vertices")
    if not hands:
        raise GraspInputError(f"{path}: no hand in the file")
    return [(v * scale, f) for v, f in hands]


def format_table(records: list[dict]) -> str:
    """A plain-text table of per-grasp records."""
    cols = [("grasp", "{:d}", None), ("vol_cm3", "{:>8.2f}", "vol_cm3"), ("depth_cm", "{:>8.2f}", "depth_cm"),
            ("contact", "{:>7s}", "in_contact"), ("sd_cm", "{:>6.2f}", "sd_cm"), ("holds", "{:>5s}", "success"),
            ("hold_rate", "{:>9.2f}", "hold_rate"), ("sd_med_cm", "{:>9.2f}", "sd_median_cm"),
            ("robust", "{:>6s}", "success_robust")]  # fmt: skip
    cols = [c for c in cols if c[2] is None or (records and c[2] in records[0])]
    lines = ["  ".join(name.rjust(max(len(name), 5)) for name, _, _ in cols)]
    for i, r in enumerate(records):
        cells = []
        for name, fmt, key in cols:
            value = i if key is None else r[key]
            text = ("yes" if value else "no") if isinstance(value, bool) else fmt.format(value).strip()
            cells.append(text.rjust(max(len(name), 5)))
        lines.append("  ".join(cells))
    return "\n".join(lines)


def run_check(cfg: CheckConfig) -> dict:
    """Judge the grasps of `cfg` and return the summary (also written to `cfg.out` when set)."""
    from c2g_core.geometry.objects import load_object  # noqa: PLC0415
    from c2g_core.metrics import check_grasps  # noqa: PLC0415
    from c2g_core.metrics.robust import PerturbConfig  # noqa: PLC0415

    t0 = time.perf_counter()
    if cfg.runs < 1:
        raise GraspInputError(f"--runs must be at least 1, got {cfg.runs}")
    if not 0.0 <= cfg.min_hold_rate <= 1.0:
        raise GraspInputError(f"--min-hold-rate must lie in [0, 1], got {cfg.min_hold_rate}")
    if cfg.out is not None and cfg.out.is_dir():
        raise GraspInputError(f"--out {cfg.out} is a folder; pass a file name such as {cfg.out / 'summary.json'}")
    hands = read_grasps(cfg.grasps, _UNITS[cfg.units])
    obj = load_object(cfg.object, units=cfg.units)
    offset = np.asarray(obj.T_file_obj, dtype=np.float64)[:3, 3]  # file frame = object frame + offset
    robust = PerturbConfig(runs=cfg.runs, seed=cfg.perturb_seed, min_hold_rate=cfg.min_hold_rate) if cfg.robust \
        else None  # fmt: skip
    groups: dict[bytes, list[int]] = {}
    for i, (_, f) in enumerate(hands):
        groups.setdefault(f.tobytes() + bytes(str(f.shape), "ascii"), []).append(i)
    records: list[dict] = [{} for _ in hands]
    parts = []
    for idx in groups.values():
        verts = np.stack([hands[i][0] for i in idx]) - offset
        checks = check_grasps(obj, verts, hands[idx[0]][1], simulate=True, workers=cfg.workers, robust=robust,
                              progress=cfg.progress)  # fmt: skip
        parts.append(checks)
        for j, i in enumerate(idx):
            records[i] = checks.record(j)
    summary = {"object": str(cfg.object), "grasps_file": str(cfg.grasps), "units": cfg.units,
               **_rates(records, cfg.min_hold_rate),
               "settings": {"perturb_seed": cfg.perturb_seed, "runs": cfg.runs if cfg.robust else 0,
                            "min_hold_rate": cfg.min_hold_rate},
               "seconds": time.perf_counter() - t0, "grasps": records}  # fmt: skip
    if cfg.out is not None:
        write_text_atomic(cfg.out, json.dumps(summary, indent=2))
    return summary


def _rates(records: list[dict], min_hold_rate: float) -> dict:
    """GSR, E-GSR and R-GSR of per-grasp records (the ones that were measured)."""
    from c2g_core.metrics.success import expected_success_rate, robust_success_rate, success_rate  # noqa: PLC0415

    vol = np.array([r["vol_cm3"] for r in records])
    out = {"num_grasps": len(records), "gsr_pct": success_rate(vol, np.array([r["sd_cm"] for r in records]))}
    if records and "hold_rate" in records[0]:
        rate = np.array([r["hold_rate"] for r in records])
        out |= {"egsr_pct": expected_success_rate(vol, rate), "rgsr_pct": robust_success_rate(vol, rate, min_hold_rate)}
    return out


def main(cfg: Annotated[CheckConfig, tyro.conf.arg(name="")]) -> None:
    """Judge a grasp set of one object: penetration volume and depth, contact, the paper's simulation displacement
    (SD, one pybullet run, success = Vol < 5 cm³ and SD < 2 cm), and the robust test (the share of perturbed
    simulations that hold, success_robust = Vol < 5 cm³ and hold_rate at least --min-hold-rate).

    Prints a per-grasp table and the set's GSR, E-GSR (expected GSR over the perturbations) and R-GSR (robust
    GSR). Exit code 0 when the grasps were judged, 2 with one line on bad input.
    """
    logging.basicConfig(level=logging.WARNING, format="%(message)s")
    summary = run_check(cfg)  # user errors end in one line (the c2g entry point)
    print(format_table(summary["grasps"]))
    line = f"{summary['num_grasps']} grasps: GSR {summary['gsr_pct']:.1f} %"
    if "egsr_pct" in summary:
        line += (f", E-GSR {summary['egsr_pct']:.1f} %, R-GSR {summary['rgsr_pct']:.1f} % "
                 f"({cfg.runs} perturbed simulations per grasp, seed {cfg.perturb_seed})")  # fmt: skip
    print(line)
    if cfg.out is not None:
        print(f"wrote {cfg.out}")
