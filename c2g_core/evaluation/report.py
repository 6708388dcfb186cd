"""Reports of an evaluation: table.md beside the paper's published numbers, the Fig. 4 scatter, the Fig. 5 t-SNE.

Every function takes the results in their results.json form (:meth:`EvalResults.to_dict`).

The published numbers are those of the paper's Table 1 (ObMan and ContactPose test sets) and Table 2 (ablation on
the ContactPose test set); "Var" there is the ± standard deviation of SD.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from c2g_core.atomic import write_text_atomic
from c2g_core.data.store import write_npz_atomic
from c2g_core.evaluation.rows import registered_rows, table_order

if TYPE_CHECKING:
    from c2g_core.evaluation.config import EvalConfig
    from c2g_core.evaluation.objects import EvalObject
    from c2g_core.evaluation.rows import RowGrasps

log = logging.getLogger(__name__)

_KEYS = ("dep_cm", "vol_cm3", "sd_mean_cm", "sd_std_cm", "cr_pct", "div_cm", "gsr_pct")


def _row(*values: float | None) -> dict[str, float | None]:
    return dict(zip(_KEYS, values))


PAPER_TABLE1: dict[str, dict[str, dict[str, float | None]]] = {
    "ObMan": {
        "GrabNet": _row(0.61, 8.31, 1.78, 2.71, 98.25, 7.93, 27.60),
        "GraspField": _row(0.56, 6.05, 2.07, 2.81, 89.40, None, None),
        "GraspTTA": _row(0.45, 5.14, 1.62, 2.18, 99.05, 8.07, 47.88),
        "Ours": _row(0.44, 3.94, 1.60, 2.28, 100.00, 10.14, 61.37),
        "GT": _row(0.01, 1.70, 1.66, 2.44, 100.00, 7.86, 87.12),
    },
    "ContactPose": {
        "GrabNet": _row(0.92, 16.74, 1.04, 1.60, 97.42, 5.92, 16.89),
        "GraspTTA": _row(0.79, 6.01, 1.52, 1.41, 97.67, 7.32, 42.31),
        "Ours": _row(0.36, 4.15, 1.40, 1.98, 98.85, 7.91, 58.97),
        "GT": _row(0.51, 5.91, 1.06, 1.13, 99.65, 7.03, 41.78),
    },
}
"""The paper's Table 1: dataset → method → metrics (None where the paper has '-')."""

PAPER_TABLE2: dict[str, dict[str, float | None]] = {
    "Param2Mesh": _row(1.02, 17.18, 1.14, 1.80, 88.81, 6.31, 21.19),
    "Ours w/o PAP": _row(0.60, 7.31, 1.08, 1.18, 98.85, 7.40, 35.71),
    "Ours global opt": _row(0.58, 6.67, 1.58, 1.79, 96.23, 7.56, 39.27),
    "Ours": _row(0.36, 4.15, 1.40, 1.98, 98.85, 7.91, 58.97),
    "Ours w/o PAP (GT)": _row(0.56, 6.73, 0.98, 0.97, 100.00, 6.79, 39.94),
    "Ours (GT)": _row(0.40, 3.98, 1.06, 1.13, 99.65, 7.03, 65.37),
}
"""The paper's Table 2 (self comparison on the ContactPose test set)."""


_ROBUST_KEYS = ("egsr_pct", "rgsr_pct")
"""Robust-test columns (not in the paper)."""
_HEADER = ("| Methods | Source | Dep (cm) ↓ | Vol (cm³) ↓ | SD Mean (cm) ↓ | SD Var (cm) ↓ | CR (%) ↑ | Div (cm) ↑ "
           "| GSR (%) ↑ | E-GSR (%) ↑ | R-GSR (%) ↑ | Vol filled (cm³) | grasps |")  # fmt: skip
_RULE = "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"


def _fmt(v: float | None, key: str = "") -> str:
    if v is None:
        return "–"
    return f"±{v:.2f}" if key == "sd_std_cm" else f"{v:.2f}"


def _cells(values: dict[str, Any] | None) -> list[str]:
    if values is None:
        return ["–"] * len(_KEYS)
    return [_fmt(values.get(k), k) for k in _KEYS]


def format_rows(rows: dict[str, dict[str, float]]) -> str:
    """A plain-text table of our rows (for the terminal)."""
    keys = (*_KEYS, *(k for k in _ROBUST_KEYS if all(k in r for r in rows.values())))
    head = f"{'row':<20}" + "".join(f"{k:>12}" for k in (*keys, "num_grasps"))
    lines = [head]
    for name in table_order():
        if name in rows:
            r = rows[name]
            lines.append(f"{name:<20}" + "".join(f"{r[k]:>12.2f}" for k in keys) + f"{r['num_grasps']:>12d}")
    return "\n".join(lines)


def _refine_summary(cfg: dict) -> str:
    r = cfg["refine"]
    extra = "".join(f" + {r[key]:g}·{name}" for key, name in (("w_hand_sdf", "hand-in-object"), ("w_grip", "grip"),
                                                             ("w_touch", "touch")) if r.get(key, 0) > 0)  # fmt: skip
    how = [f"{r['lr_schedule']} learning rate"] if r.get("lr_schedule", "constant") != "constant" else []
    if r.get("settle_stop"):
        how.append(f"a grasp stops once its hand moved ≤ {1e3 * r['settle_m']:g} mm in {r['settle_window']} steps")
        if r.get("clear_stop"):
            how[-1] += f" or no object point was inside it for {r['settle_window']} steps"
    return (f"{r['steps']} Adam steps, lr {r['lr']:g}, weights {r['w_cst']:g}·L_cst ({r['consistency_reduction']} over "
            f"points) + {r['w_ptr']:g}·L_ptr + {r['w_reg']:g}·‖θ − θ0‖{extra}"
            + "".join(f"; {h}" for h in how))  # fmt: skip


def write_table(path: Path, results: dict) -> None:
    """Write table.md: our rows in the paper's Table 2 layout with the published numbers beside them."""
    rows, cfg, meta = results["rows"], results["config"], results["meta"]
    n_obj = len(meta["objects"])
    n_gt = sum(1 for o in meta["objects"] if o["num_gt"])
    sim = cfg["sim"]
    sd_setting = f"{sim['steps']} × 1/{round(1 / sim['dt'])} s, gravity {tuple(sim['gravity_dir'])} of the object frame"
    if cfg["strict"] or sim["strict"]:
        sd_setting = "strict: 1 s of gravity along each of ±x, ±y, ±z, worst case"
    lines = [
        "# c2g evaluation",
        "",
        f"Objects: {n_obj} from `{' '.join(cfg['objects'])}` ({n_gt} with GT grasps); K = {cfg['grasps_per_object']} "
        f"grasps per object and row; seed {cfg['seed']}; {cfg['engine']['num_points']} points; weights: "
        f"{meta['checkpoint']}; hand: {meta['hand']}. Refinement: {_refine_summary(cfg)}."
        + "".join(f" {r.name} (not in the paper): "
                  + r.doc.replace("{candidates}", str(cfg.get("candidates", 4)))
                  .replace("{rank_runs}", str(cfg.get("rank_runs", 2)))
                  for r in registered_rows() if not r.in_paper and r.name in rows),
        "",
        f"Metrics as the peer code computes them: depth = max over hand vertices inside the object of the distance "
        f"to its surface; Vol = object shell voxels ({cfg['penetration']['pitch'] * 100:g} cm) inside the closed hand "
        f"(the filled-voxel variant in its own column); SD = pybullet displacement of the object held by the static "
        f"hand ({sd_setting}); CR = a vertex inside or within 5 mm; GSR = Vol < 5 cm³ and SD < 2 cm; Div = "
        f"{meta['diversity']}. Var is the ± standard deviation of SD. E-GSR and R-GSR (not in the paper) come from "
        f"{cfg.get('robust_runs', 0)} perturbed simulations per grasp (start pose, decomposition, hand mesh, solver "
        f"iterations; seed {cfg.get('perturb_seed', 0)}): E-GSR is the mean share that holds (0 where Vol ≥ 5 cm³), "
        f"R-GSR the share of grasps with Vol < 5 cm³ holding in at least {cfg.get('min_hold_rate', 0.5):.0%} of "
        "them.",
        "",
        "## Ablation (the paper's Table 2 layout)",
        "",
        "The paper's rows are on the ContactPose test set (Table 2) and, for Ours and GT, ObMan (Table 1); they are "
        "shown for reference only: the object sets differ.",
        "",
        _HEADER,
        _RULE,
    ]
    paper_rows = {r.name for r in registered_rows() if r.in_paper}
    for name in table_order():
        ours = rows.get(name)
        if ours is None and name not in paper_rows:
            continue
        extra = ["–"] * 4 if ours is None else [*(_fmt(ours.get(k)) for k in _ROBUST_KEYS),
                                                _fmt(ours.get("vol_filled_cm3")), str(ours["num_grasps"])]
        lines.append(f"| {name} | c2g, this run | " + " | ".join(_cells(ours) + extra) + " |")
        cp = PAPER_TABLE2.get(name) or PAPER_TABLE1["ContactPose"].get(name)
        tab = "Tab. 2" if name in PAPER_TABLE2 else "Tab. 1"
        if cp is not None:
            lines.append(f"| | paper, ContactPose ({tab}) | " + " | ".join(_cells(cp) + ["–"] * 4) + " |")
        ob = PAPER_TABLE1["ObMan"].get(name)
        if ob is not None:
            lines.append("| | paper, ObMan (Tab. 1) | " + " | ".join(_cells(ob) + ["–"] * 4) + " |")
    lines += ["", "## The paper's Table 1 (comparison with the state of the art, for reference)", "",
              "| Dataset | Methods | Dep | Vol | SD Mean | SD Var | CR | Div | GSR |",
              "|---|---|---:|---:|---:|---:|---:|---:|---:|"]  # fmt: skip
    for dataset, methods in PAPER_TABLE1.items():
        for method, values in methods.items():
            lines.append(f"| {dataset} | {method} | " + " | ".join(_cells(values)) + " |")
    write_text_atomic(path, "\n".join(lines) + "\n")


def _plt():
    import matplotlib  # noqa: PLC0415  (heavy; only when plotting)

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415

    return plt


def plot_scatter(path: Path, results: dict) -> None:
    """Ptr-Vol vs SD, one point per grasp, one panel per row, the success box in green (paper Fig. 4)."""
    from matplotlib.patches import Rectangle  # noqa: PLC0415

    plt = _plt()
    names = [n for n in table_order() if n in results["rows"]]
    cols = min(4, max(1, len(names)))
    nrows = (len(names) + cols - 1) // cols
    fig, axes = plt.subplots(nrows, cols, figsize=(3.6 * cols, 3.2 * nrows), squeeze=False, sharex=True, sharey=True)
    vol_all = np.array([g["vol_cm3"] for g in results["grasps"]] or [0.0])
    sd_all = np.array([g["sd_cm"] for g in results["grasps"]] or [0.0])
    xmax = max(10.0, float(np.percentile(vol_all, 98)) * 1.1)
    ymax = max(4.0, float(np.percentile(sd_all, 98)) * 1.1)
    for ax, name in zip(axes.flat, names):
        rec = [g for g in results["grasps"] if g["row"] == name]
        vol = np.array([g["vol_cm3"] for g in rec])
        sd = np.array([g["sd_cm"] for g in rec])
        ok = np.array([g["success"] for g in rec], dtype=bool)
        ax.add_patch(Rectangle((0, 0), 5.0, 2.0, fill=False, edgecolor="green", linewidth=1.5))
        ax.scatter(np.minimum(vol[~ok], xmax), np.minimum(sd[~ok], ymax), s=8, c="tab:red", alpha=0.6)
        ax.scatter(vol[ok], sd[ok], s=8, c="tab:green", alpha=0.7)
        ax.set_title(f"{name} (GSR {results['rows'][name]['gsr_pct']:.1f} %)", fontsize=9)
        ax.set_xlim(0, xmax)
        ax.set_ylim(0, ymax)
        ax.grid(alpha=0.3)
    for ax in axes.flat[len(names):]:
        ax.axis("off")
    for ax in axes[-1]:
        ax.set_xlabel("Ptr-Vol (cm³)")
    for ax in axes[:, 0]:
        ax.set_ylabel("SD (cm)")
    fig.suptitle("Penetration volume vs simulation displacement (green box: success; values clipped at the edges)",
                 fontsize=10)  # fmt: skip
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def embed_2d(x: np.ndarray, seed: int) -> tuple[np.ndarray, str]:
    """2-D embedding of the rows of ``x``: t-SNE (scikit-learn) where possible, else PCA; returns (Y, method)."""
    x = np.asarray(x, dtype=np.float64)
    if len(x) >= 5:
        try:
            from sklearn.manifold import TSNE  # noqa: PLC0415  (optional: scikit-learn)

            perplexity = float(min(30.0, max(2.0, (len(x) - 1) / 3.0)))
            method = "exact" if len(x) <= 2000 else "barnes_hut"  # exact is faster and steadier for small sets
            tsne = TSNE(n_components=2, perplexity=perplexity, init="pca", random_state=seed, method=method)
            y = tsne.fit_transform(x)
            return np.asarray(y), "t-SNE"
        except ImportError:
            log.warning("scikit-learn is not installed: tsne_pose.png falls back to PCA")
    centred = x - x.mean(axis=0)
    if len(x) < 2:
        return np.zeros((len(x), 2)), "PCA"
    _, _, vt = np.linalg.svd(centred, full_matrices=False)
    y = centred @ vt[:2].T
    return np.pad(y, ((0, 0), (0, 2 - y.shape[1]))), "PCA"


def plot_tsne(path: Path, groups: list[RowGrasps], objects: list[EvalObject], results: dict, cfg: EvalConfig) -> None:
    """t-SNE of the 48-D pose parameters θ (global orientation + articulation, axis-angle) of GT and generated
    grasps, one panel per object (paper Fig. 5): GT (all its grasps), Ours and, if run, Param2Mesh."""
    plt = _plt()
    ok = {(g["row"], g["object"], g["index"]): g["success"] for g in results["grasps"]}
    ranked = sorted(objects, key=lambda o: -(0 if o.gt is None else len(o.gt["transl"])))[: max(1, cfg.tsne_objects)]
    fig, axes = plt.subplots(1, len(ranked), figsize=(4.2 * len(ranked), 4.0), squeeze=False)
    colours = {"GT": "black", "Ours": "tab:orange", "Param2Mesh": "tab:blue"}
    rng = np.random.default_rng(cfg.seed)
    for ax, obj in zip(axes[0], ranked):
        sets: dict[str, np.ndarray] = {}
        if obj.gt is not None:
            theta = np.concatenate([obj.gt["global_orient"], obj.gt["hand_pose"]], axis=1)
            if len(theta) > cfg.tsne_max_per_set:
                theta = theta[np.sort(rng.choice(len(theta), cfg.tsne_max_per_set, replace=False))]
            sets["GT"] = theta
        for g in groups:
            if g.object != obj.name or g.row not in ("Ours", "Param2Mesh"):
                continue
            theta = np.concatenate([g.params["global_orient"], g.params["hand_pose"]], axis=1)
            good = np.array([ok[(g.row, g.object, i)] for i in range(len(theta))], dtype=bool)
            if cfg.tsne_successful_only and good.sum() >= 3:
                theta = theta[good]
            sets[g.row] = theta[: cfg.tsne_max_per_set]
        if not sets:
            ax.axis("off")
            continue
        stacked = np.concatenate(list(sets.values()))
        y, method = embed_2d(stacked, cfg.seed)
        start = 0
        for name, theta in sets.items():
            part = y[start : start + len(theta)]
            start += len(theta)
            ax.scatter(part[:, 0], part[:, 1], s=10, c=colours[name], alpha=0.7, label=f"{name} ({len(theta)})")
        note = "" if obj.gt is not None else " (no GT grasps)"
        ax.set_title(f"{obj.name}{note}: {method}", fontsize=9)
        ax.set_xticks([])
        ax.set_yticks([])
        ax.legend(fontsize=8)
    fig.suptitle("Pose parameters θ of GT and generated grasps" +
                 (" (generated: successful ones where ≥ 3)" if cfg.tsne_successful_only else ""), fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def write_poses(path: Path, groups: list[RowGrasps]) -> None:
    """poses.npz: the evaluated hand parameters (row, object, index, global_orient, hand_pose, transl)."""
    if not groups:
        return
    arrays = {
        "row": np.concatenate([np.full(len(g.verts), g.row, dtype="<U32") for g in groups]),
        "object": np.concatenate([np.full(len(g.verts), g.object, dtype="<U96") for g in groups]),
        "index": np.concatenate([np.arange(len(g.verts)) for g in groups]).astype(np.int64),
        **{k: np.concatenate([g.params[k] for g in groups]).astype(np.float32)
           for k in ("global_orient", "hand_pose", "transl")},
    }  # fmt: skip
    write_npz_atomic(path, arrays)
