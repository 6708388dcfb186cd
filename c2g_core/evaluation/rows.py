"""The rows of an evaluation: each a named, documented way of making K hands for one object.

A :class:`Row` has a short key (``--rows``), the display name of the paper's tables, a place in them and a
``make`` function that turns a :class:`RowContext` into hand parameters (or None where the row does not apply, e.g.
a GT row on an object without GT grasps). Every row of one object sees the same context, which computes the shared
stages once: the latent codes and the contact maps C′ sampled from them, GraspNet's hands for those maps, the GT
subset and GraspNet's hands for the GT contact maps. So rows differ only in the stage the ablation changes.

The built-in rows are the paper's (Table 2 and the GT row) and ``pap-ranked``. A tool adds a row by
:func:`register_row` (never by patching), and ``c2g eval`` runs it like any other when ``cfg.rows`` names its key.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
from collections.abc import Callable
from typing import Literal

import numpy as np
import torch

from c2g_core.evaluation.config import EvalConfig
from c2g_core.evaluation.objects import EvalObject
from c2g_core.geometry.contact import compute_contact_map
from c2g_core.pipeline import GraspEngine, GraspPrediction, SamplingConfig
from c2g_core.structs import HandParams


@dataclasses.dataclass(frozen=True)
class RowGrasps:
    """The grasps of one row for one object."""

    row: str
    """The row's display name."""
    object: str
    """The object's name."""
    verts: np.ndarray
    """(K, V, 3) float32 posed hands, object frame, metres."""
    params: dict[str, np.ndarray]
    """`global_orient` (K, 3), `hand_pose` (K, 45, absolute axis-angle), `transl` (K, 3)."""


def object_seed(seed: int, name: str) -> int:
    """A per-object seed derived from the run seed and the object name (stable across runs and machines)."""
    return int.from_bytes(hashlib.sha256(f"eval:{seed}:{name}".encode()).digest()[:4], "little")


def gt_subset(num_gt: int, k: int, seed: int) -> np.ndarray:
    """Indices of the GT grasps an object's GT rows use: all of them when there are at most ``k``, else a sorted
    random choice of ``k`` seeded by the object's seed (:func:`object_seed`)."""
    if num_gt <= k:
        return np.arange(num_gt)
    return np.sort(np.random.default_rng(seed).choice(num_gt, k, replace=False))


class RowContext:
    """The shared stages of every row of one object, each computed on first use."""

    def __init__(self, engine: GraspEngine, obj: EvalObject, cfg: EvalConfig) -> None:
        self.engine, self.obj, self.cfg = engine, obj, cfg
        self.k = cfg.grasps_per_object
        self.seed = object_seed(cfg.seed, obj.name)
        self._refined: dict[str, HandParams] = {}

    @functools.cached_property
    def contact(self) -> np.ndarray:
        """(K, N) contact maps C′ decoded from K latent codes sampled (from the run's prior) with the object's seed."""
        z = self.engine.sample_latents(self.k, self.seed, self.cfg.prior, self.obj.mesh, self.cfg.neighbour_objects)
        return self.engine.decode_contact(self.obj.mesh, z)

    @functools.cached_property
    def prediction(self) -> GraspPrediction:
        """GraspNet's hands for :attr:`contact`."""
        return self.engine.predict_grasp(self.obj.mesh, self.contact)

    def refine(self, contact: np.ndarray, params: HandParams, mode: str) -> HandParams:
        """``params`` refined against ``contact`` with the run's refinement settings in ``mode``."""
        cfg = dataclasses.replace(self.cfg.refine, mode=mode)
        return self.engine.refine(self.obj.mesh, contact, params, record=False, cfg=cfg).params

    def refined(self, mode: str) -> HandParams:
        """:attr:`prediction` refined against :attr:`contact` in ``mode`` (computed once per mode)."""
        if mode not in self._refined:
            self._refined[mode] = self.refine(self.contact, self.prediction.params, mode)
        return self._refined[mode]

    @functools.cached_property
    def gt(self) -> HandParams | None:
        """Up to K GT grasps of the object (a seeded subset when it has more); None without GT grasps."""
        if self.obj.gt is None:
            return None
        idx = gt_subset(len(self.obj.gt["transl"]), self.k, self.seed)
        return HandParams.from_numpy(*(self.obj.gt[n][idx] for n in ("global_orient", "hand_pose", "transl")))

    @functools.cached_property
    def gt_contact(self) -> np.ndarray | None:
        """The paper's contact maps ``1 − tanh(100 d)`` of the :attr:`gt` hands; None without GT grasps."""
        if self.gt is None:
            return None
        verts = torch.as_tensor(self.engine.hand_vertices(self.gt))
        points = torch.tensor(np.asarray(self.obj.mesh.points, dtype=np.float32))[None].expand(len(verts), -1, -1)
        with torch.no_grad():
            return compute_contact_map(points, verts).numpy()

    @functools.cached_property
    def gt_prediction(self) -> GraspPrediction | None:
        """GraspNet's hands for :attr:`gt_contact`; None without GT grasps."""
        return None if self.gt_contact is None else self.engine.predict_grasp(self.obj.mesh, self.gt_contact)


@dataclasses.dataclass(frozen=True)
class Row:
    """One row of the evaluation."""

    key: str
    """Short key, as given to `--rows`."""
    name: str
    """Display name in tables and results.json (the paper's where it has the row)."""
    doc: str
    """What the row is, in one sentence (``{candidates}`` and ``{rank_runs}`` stand for the run's settings)."""
    make: Callable[[RowContext], HandParams | None]
    """The row's hands for one object, or None where the row does not apply to it."""
    table_order: float
    """Position in the tables (ascending)."""
    in_paper: bool = True
    """Rows of the paper are run by default and listed in tables even when not run."""


_REGISTRY: dict[str, Row] = {}


def register_row(row: Row) -> Row:
    """Add a row (its key and name must be new); returns it."""
    if row.key in _REGISTRY or any(r.name == row.name for r in _REGISTRY.values()):
        raise ValueError(f"a row with key {row.key!r} or name {row.name!r} is already registered")
    _REGISTRY[row.key] = row
    return row


def registered_rows() -> tuple[Row, ...]:
    """Every registered row, in registration (generation) order."""
    return tuple(_REGISTRY.values())


def get_row(key: str) -> Row:
    """The row of ``key``, or a ValueError that lists the known keys."""
    try:
        return _REGISTRY[key]
    except KeyError:
        raise ValueError(f"unknown row {key!r}; known rows: {', '.join(_REGISTRY)}") from None


def row_names() -> dict[str, str]:
    """Row key → display name, in registration order."""
    return {r.key: r.name for r in _REGISTRY.values()}


def table_order() -> tuple[str, ...]:
    """Display names in table order."""
    return tuple(r.name for r in sorted(_REGISTRY.values(), key=lambda r: r.table_order))


def generate_rows(engine: GraspEngine, obj: EvalObject, cfg: EvalConfig) -> list[RowGrasps]:
    """Run every requested row on one object; all rows share one :class:`RowContext`."""
    wanted = {get_row(k).key for k in cfg.rows}
    ctx = RowContext(engine, obj, cfg)
    out: list[RowGrasps] = []
    for row in registered_rows():
        if row.key not in wanted:
            continue
        params = row.make(ctx)
        if params is None:
            continue
        p = {n: np.asarray(v, dtype=np.float32) for n, v in params.to_numpy().items()}
        out.append(RowGrasps(row.name, obj.name, engine.hand_vertices(params).astype(np.float32), p))
    return out


# ----------------------------------------------------------------------------- the built-in rows
def _param2mesh(ctx: RowContext) -> HandParams | None:
    if ctx.engine.param2mesh is None:
        return None
    return ctx.engine.predict_param2mesh(ctx.obj.mesh, ctx.k, ctx.seed).params


def _pap_ranked(ctx: RowContext, rank_by: Literal["proxy", "simulation"] = "proxy") -> HandParams:
    refine = dataclasses.replace(ctx.cfg.refine, mode="pap")
    cfg = SamplingConfig(num_grasps=ctx.k, seed=ctx.seed, candidates=ctx.cfg.candidates, prior=ctx.cfg.prior,
                         neighbour_objects=ctx.cfg.neighbour_objects, refine=refine, rank_by=rank_by,
                         rank_runs=ctx.cfg.rank_runs)  # fmt: skip
    res = ctx.engine.synthesize(ctx.obj.mesh, cfg)
    return HandParams.from_numpy(res.global_orient, res.hand_pose, res.transl)


def _pap_sim_ranked(ctx: RowContext) -> HandParams:
    return _pap_ranked(ctx, "simulation")


def _pap_gt(ctx: RowContext) -> HandParams | None:
    if ctx.gt_prediction is None or ctx.gt_contact is None:
        return None
    return ctx.refine(ctx.gt_contact, ctx.gt_prediction.params, "pap")


# Registration order is generation order (the order of results.json); table_order is the paper's.
register_row(Row("param2mesh", "Param2Mesh", "The end-to-end CVAE baseline over hand parameters (needs its weights).",
                 _param2mesh, 0))  # fmt: skip
register_row(Row("pap-ranked", "Ours, ranked", "M·K PAP hands (M = {candidates}), the best K kept by penetration "
                 "volume under 5 cm³ and then the grip loss.", _pap_ranked, 3.5, in_paper=False))  # fmt: skip
register_row(Row("pap-sim-ranked", "Ours, ranked in simulation", "M·K PAP hands (M = {candidates}), the best K "
                 "kept by penetration volume under 5 cm³, then the hold rate in {rank_runs} pybullet runs disjoint "
                 "from the evaluation's, then the grip loss.", _pap_sim_ranked, 3.6, in_paper=False))  # fmt: skip
register_row(Row("wo-pap", "Ours w/o PAP", "GraspNet's hands for the sampled contact maps C′, unrefined.",
                 lambda ctx: ctx.prediction.params, 1))  # fmt: skip
register_row(Row("global", "Ours global opt", "The same hands refined over all parameters.",
                 lambda ctx: ctx.refined("global"), 2))  # fmt: skip
register_row(Row("pap", "Ours", "The same hands refined by penetration-aware partial optimisation (the paper).",
                 lambda ctx: ctx.refined("pap"), 3))  # fmt: skip
register_row(Row("gt", "GT", "Up to K GT grasps of the object.", lambda ctx: ctx.gt, 6))
register_row(Row("wo-pap-gt", "Ours w/o PAP (GT)", "GraspNet fed the GT contact maps (recomputed from the GT hands).",
                 lambda ctx: None if ctx.gt_prediction is None else ctx.gt_prediction.params, 4))  # fmt: skip
register_row(Row("pap-gt", "Ours (GT)", "Those hands refined with PAP.", _pap_gt, 5))
