"""``GraspEngine``: the hand model and the three networks loaded once, and the pipeline as pure batched calls.

Every call takes an :class:`~c2g_core.geometry.ObjectMesh` (from ``load_object``) and works in its (centred)
object frame; per-object data (point tensor, SDF grid, ContactCVAE condition features) is cached by object.
"""

from __future__ import annotations

import copy
import dataclasses
import logging
import threading
import time
from collections import OrderedDict
from pathlib import Path
from typing import Literal

import numpy as np
import torch
from jaxtyping import Float
from torch import Tensor

from c2g_core.assets import DEFAULT_CHECKPOINT_DIR
from c2g_core.device import DeviceSpec, resolve_device
from c2g_core.errors import UserInputError
from c2g_core.geometry.objects import ObjectMesh
from c2g_core.geometry.sdf import SdfGrid, build_sdf_grid
from c2g_core.hand.mano import default_hand
from c2g_core.hand.model import HandModel
from c2g_core.networks import ContactCVAE, GraspNet, Param2Mesh
from c2g_core.networks.conditional_prior import CONDITIONAL_PRIOR_FILE, ConditionalPrior, load_conditional_prior
from c2g_core.networks.contact_cvae import ConditionFeatures
from c2g_core.networks.latent_prior import (
    NEIGHBOUR_OBJECTS,
    OBJECT_PRIORS,
    TRAINING_CODES_FILE,
    LatentPrior,
    LatentPriorChoice,
    TrainingCodes,
    load_training_codes,
    resolve_prior,
    sample_codes,
)
from c2g_core.refine import BLOCK_NAMES, RefineConfig, RefineResult, refine_grasp
from c2g_core.refine.pool import RefinePool, resolve_processes
from c2g_core.refine.ranking import (
    RANK_PERTURB,
    RankChoice,
    RankConfig,
    rank_grasps,
    resolve_rank_by,
    score_grasps,
)
from c2g_core.structs import GraspResult, HandParams
from c2g_core.workers import WorkerDiedError

log = logging.getLogger(__name__)


CHECKPOINT_FILES = {"contact": "contact_cvae.safetensors", "grasp": "graspnet.safetensors",
                    "param2mesh": "param2mesh.safetensors"}  # fmt: skip
LATENT_DIRECTIONS_FILE = "contact_latent_directions.safetensors"
"""Principal directions of the ContactCVAE's posterior means over training maps (``tools/latent_directions.py``)."""


@dataclasses.dataclass(frozen=True)
class LatentDirections:
    """Principal directions of the latent codes of training contact maps: ``mean + Σ_i s_i · std_i · directions_i``
    moves a code ``s_i`` standard deviations along direction ``i``."""

    mean: np.ndarray  # (D,)
    directions: np.ndarray  # (k, D), unit rows
    std: np.ndarray  # (k,)

    def offset(self, steps: np.ndarray) -> np.ndarray:
        """(D,) latent offset for ``steps`` (k,) standard deviations along each direction."""
        s = np.asarray(steps, np.float64)[: len(self.std)]
        return (s * self.std[: len(s)]) @ self.directions[: len(s)]


def load_latent_directions(checkpoint_dir: str | Path | None = None) -> LatentDirections | None:
    """The shipped (or ``checkpoint_dir``'s) latent directions, or None when the file is absent."""
    from safetensors.numpy import load_file

    path = Path(checkpoint_dir if checkpoint_dir is not None else DEFAULT_CHECKPOINT_DIR) / LATENT_DIRECTIONS_FILE
    if not path.is_file():
        return None
    t = load_file(str(path))
    return LatentDirections(t["mean"].astype(np.float64), t["directions"].astype(np.float64),
                            t["std"].astype(np.float64))  # fmt: skip


@dataclasses.dataclass
class _ObjectCache:
    points: torch.Tensor  # (1, N, 3)
    normals: torch.Tensor  # (1, N, 3)
    sdf: SdfGrid
    condition: ConditionFeatures


@dataclasses.dataclass(frozen=True)
class GraspPrediction:
    """GraspNet's hands for a batch of contact maps (object frame)."""

    params: HandParams
    vertices: np.ndarray  # (K, V, 3)


def slerp(z_a: np.ndarray, z_b: np.ndarray, alphas: np.ndarray) -> np.ndarray:
    """Spherical interpolation between two latent codes (linear where they are (anti)parallel)."""
    na, nb = np.linalg.norm(z_a), np.linalg.norm(z_b)
    cos = float(np.clip(z_a @ z_b / max(na * nb, 1e-12), -1.0, 1.0))
    omega = np.arccos(cos)
    if omega < 1e-4 or np.pi - omega < 1e-4:
        return (1 - alphas)[:, None] * z_a + alphas[:, None] * z_b
    s = np.sin(omega)
    return (np.sin((1 - alphas) * omega) / s)[:, None] * z_a + (np.sin(alphas * omega) / s)[:, None] * z_b


def _with_overrides(cfg: RefineConfig | None, mode: str | None, steps: int | None) -> RefineConfig:
    """``cfg`` (or the default) with ``mode`` and ``steps`` replaced where they are given."""
    cfg = cfg if cfg is not None else RefineConfig()
    changes = {k: v for k, v in (("mode", mode), ("steps", steps)) if v is not None}
    return dataclasses.replace(cfg, **changes) if changes else cfg


class MissingWeightsError(UserInputError, FileNotFoundError):
    """The weights folder lacks the networks' checkpoints."""


@dataclasses.dataclass(frozen=True)
class EngineConfig:
    """Which weights and which hand the pipeline runs with (shared by every command that runs it)."""

    checkpoint: Path | None = None
    """Folder with contact_cvae.safetensors and graspnet.safetensors (param2mesh.safetensors optional); None uses
    the shipped weights in assets/checkpoints."""
    hand: str = "default"
    """'default' for the embedded CC0 hand, or a MANO_RIGHT.pkl / an .npz made by `c2g convert-mano`."""
    num_points: int = 2048
    """Object surface points sampled for the networks and the contact maps."""
    sdf_resolution: int = 64
    """Resolution of the object SDF grid used by the refinement losses."""
    device: DeviceSpec = "auto"
    """Where the networks and the refinement run: auto (a CUDA GPU when torch sees one), cpu or cuda. Inputs and
    outputs stay numpy either way; the simulation always runs on the CPU."""


DEFAULT_CANDIDATES = 8
"""Hands made per hand returned by default (``c2g generate``, ``GraspEngine.synthesize``), ranked by
:data:`DEFAULT_RANK_BY`. Measured with the shipped weights, 8 grasps per object (docs/results.md, "Ranking in
simulation" and "Four ranking runs"): test E-GSR 66 % against 21 % for the paper's pipeline (M = 1) and 44 % for 4
hands ranked by the proxy; on val, where the choice was made, 76 % against 24 %. The rule to revert: set this to 1 (and
:data:`DEFAULT_RANK_BY` to "proxy"), and every default is the paper's pipeline again; ``c2g eval``'s rows do not read
either."""

DEFAULT_RANK_BY: RankChoice = "auto"
"""How the default candidates are ranked: in simulation where pybullet is installed (``make install`` installs it),
by the simulation-free proxy elsewhere (:func:`c2g_core.refine.ranking.resolve_rank_by`)."""

DEFAULT_RANK_RUNS = RANK_PERTURB.runs
"""Perturbed pybullet runs per candidate of a ``simulation`` ranking by default (:data:`RANK_PERTURB`)."""


DEFAULT_PRIOR: LatentPriorChoice = "standard"
"""Where the default latent codes come from (``c2g generate``, ``GraspEngine.synthesize``, the viewer's "Make best
grasps"): N(0, I), the paper's. With :data:`DEFAULT_REFINE`'s touch terms, the ``neighbours`` prior raises val E-GSR
of one hand per grasp from 28.3 to 41.8 %, but the ranked default only by +5.1 points (−1.2 … +12.7, two draws of
the codes pooled) and with less diversity (3.7–3.8 against 4.0 cm; docs/results.md, "Keeping the contacts and
drawing the codes of similar objects"), so neither is a default yet (rule: a default changes on a paired val
interval above zero). To switch both: "auto" here and
``RefineConfig(w_touch=2.0, w_hand_sdf=0.4)`` below."""

DEFAULT_REFINE = RefineConfig()
"""The default refinement of ``c2g generate``, ``GraspEngine.synthesize`` and "Make best grasps": the paper's
losses (see :data:`DEFAULT_PRIOR`)."""


@dataclasses.dataclass(frozen=True)
class SamplingConfig:
    """How many grasps to make for an object and how (shared by every command that makes grasps)."""

    num_grasps: int = 8
    """Grasps K to return (one per sampled contact map)."""
    seed: int = 0
    """Seed of the latent samples; the same seed gives the same grasps."""
    candidates: int = DEFAULT_CANDIDATES
    """Hands made per grasp returned (M): M·K hands are made and the K that rank best kept (penetration volume
    under 5 cm³ first, then `rank_by`; not in the paper). 1 is the paper's pipeline; the default is the best
    pipeline measured (docs/results.md, "Ranking in simulation")."""
    rank_by: RankChoice = DEFAULT_RANK_BY
    """How the M·K hands are ranked after the volume bound: 'simulation' puts first the hands that hold in more
    of `rank_runs` perturbed pybullet runs (c2g_core.refine.ranking.RANK_PERTURB; disjoint from the evaluation's), then
    the grip loss; 'proxy' uses the grip loss only (no simulation; test E-GSR 44 against 56 % at M = 4); 'auto',
    the default, is 'simulation' where pybullet is installed, else 'proxy' with a warning. The simulation costs
    about 0.07 s per run and hand made on a 2-core CPU (`c2g bench --items ranking`)."""
    rank_runs: int = DEFAULT_RANK_RUNS
    """Perturbed pybullet runs per hand of a 'simulation' ranking (the first runs of seed 1000; 4 hold more often
    than 2, test E-GSR +2.7 points; each run costs about 0.07 s per hand made)."""
    rank_workers: int | None = 0
    """Processes for the ranking's simulations: 0 in this process (safe in any script), None one per CPU core when
    at least 16 hands are simulated (needs the script's `if __name__ == "__main__":` guard; c2g generate and the
    viewer's "Make best grasps" use it). Same scores either way."""
    prior: LatentPriorChoice = DEFAULT_PRIOR
    """Where the latent codes come from: 'standard' z ~ N(0, I) (the paper), 'training-codes' (the posterior of a
    random training map, from codes shipped beside the weights), 'neighbours' (the posterior of a training map of
    one of the training objects most like this one), 'learned' (the fitted p(z | object) beside the weights)
    or 'auto' ('neighbours' where the weights' codes carry their objects, else 'standard')."""
    neighbour_objects: int = NEIGHBOUR_OBJECTS
    """Training objects the 'neighbours' prior draws its maps from (the most similar first). More give slightly
    more varied grasps that hold less often (val: 16 and 32 against 8, docs/results.md)."""
    refine: RefineConfig = DEFAULT_REFINE
    """Refinement of GraspNet's hands (mode pap, global or none; steps, learning rate, loss weights, selection)."""


COMMAND_SAMPLING = SamplingConfig(rank_workers=None, refine=dataclasses.replace(DEFAULT_REFINE, processes=None))
"""The sampling of ``c2g generate`` and the viewer's "Make best grasps": the defaults, with the ranking's simulations
and the refinement spread over the CPU cores (both commands run under the ``__main__`` guard the processes need)."""


def paper_pipeline(cfg: SamplingConfig) -> SamplingConfig:
    """``cfg`` with the paper's pipeline: one hand per grasp (no ranking), z ~ N(0, I) and the paper's refinement
    losses (no touch or hand-in-object term); its grasp count, seed, mode and steps stay."""
    return dataclasses.replace(cfg, candidates=1, prior="standard",
                               refine=dataclasses.replace(cfg.refine, w_touch=0.0, w_hand_sdf=0.0, w_grip=0.0))


def grasp_records(result: GraspResult) -> list[dict]:
    """What ``result`` says about each grasp beyond its arrays (summary.json's per-grasp fields): the refined
    blocks, whether the refinement diverged, and the share of the ranking's simulations it held in."""
    out: list[dict] = []
    for k in range(len(result)):
        rec: dict = {"diverged": bool(result.diverged[k]) if result.diverged is not None else False}
        if result.refined_blocks is not None:
            rec["refined_blocks"] = [n for n, m in zip(BLOCK_NAMES, result.refined_blocks[k]) if m]
        if result.rank_hold_rate is not None:
            rec["rank_hold_rate"] = float(result.rank_hold_rate[k])
        out.append(rec)
    return out


def load_hand(spec: str) -> HandModel:
    """The hand of an :class:`EngineConfig`: the embedded default hand, or a MANO model file."""
    if spec == "default":
        return default_hand()
    from c2g_core.hand import load_mano  # noqa: PLC0415  (reads a user's MANO file only when asked)

    return load_mano(spec, flat_hand_mean=True)


def load_engine(cfg: EngineConfig = EngineConfig()) -> GraspEngine:
    """The engine of ``cfg``: its weights and hand loaded, its SDF resolution set."""
    engine = GraspEngine.from_pretrained(cfg.checkpoint, hand=load_hand(cfg.hand), device=resolve_device(cfg.device))
    engine.sdf_resolution = cfg.sdf_resolution
    return engine


class GraspEngine:
    """Stage 1 (ContactCVAE), stage 2 (GraspNet) and stage 3 (refinement) behind one object.

    Thread-safe: calls are serialised by an internal lock, so one engine can serve several viewer clients.

    Device: the networks, the refinement and their hand run on ``device``; every input and output is numpy (or a
    CPU tensor), and ``hand`` is a CPU copy of the hand for callers that need its faces or parts (on a GPU, the
    hand object passed in goes to the device with the networks that carry it).
    """

    def __init__(
        self, hand: HandModel, cvae: ContactCVAE, graspnet: GraspNet, param2mesh: Param2Mesh | None = None,
        *, sdf_resolution: int = 64, max_cached_objects: int = 16, latent_directions: LatentDirections | None = None,
        device: torch.device | str = "cpu", training_codes: TrainingCodes | None = None,
        conditional_prior: ConditionalPrior | None = None,
    ) -> None:  # fmt: skip
        self.device = torch.device(device)
        self.hand = (hand if self.device.type == "cpu" else copy.deepcopy(hand).cpu()).eval()
        """The hand on the CPU (faces, parts and vertices for numpy callers)."""
        self.cvae = cvae.to(self.device).eval()
        self.graspnet = graspnet.to(self.device).eval()  # takes its hand (``hand`` itself, usually) to the device
        self.param2mesh = param2mesh.to(self.device).eval() if param2mesh is not None else None
        self._hand = graspnet.hand
        """The hand the computation poses, on ``device`` (GraspNet's)."""
        self.sdf_resolution = sdf_resolution
        self.latent_directions = latent_directions
        """Principal directions of the training maps' latent codes (shipped beside the weights; None if absent)."""
        self.training_codes = training_codes
        """Posterior codes of training maps for the 'training-codes' prior (shipped beside the weights; None if
        absent)."""
        self.conditional_prior = conditional_prior
        """The fitted p(z | object) of the 'learned' prior (beside the weights; None if absent)."""
        self._cache: OrderedDict[int, tuple[ObjectMesh, _ObjectCache]] = OrderedDict()
        self._max_cached = max_cached_objects
        self.lock = threading.RLock()
        self._refine_pool: RefinePool | None = None

    def refine_pool(self, processes: int | None) -> RefinePool | None:
        """The helper processes of ``RefineConfig.processes`` = ``processes`` (started on first use and kept; None
        for 1 process or off the CPU). Call it early to have them started while other work runs."""
        processes = resolve_processes(processes)
        if processes <= 1 or self.device.type != "cpu":
            return None
        if self._refine_pool is None or self._refine_pool.processes != processes:
            self.close()
            self._refine_pool = RefinePool(self._hand, processes)
        return self._refine_pool

    def close(self) -> None:
        """Stop the refinement's helper processes, if any (the engine starts new ones when asked again)."""
        pool, self._refine_pool = self._refine_pool, None
        if pool is not None:
            pool.close()

    @classmethod
    def from_pretrained(
        cls, checkpoint_dir: str | Path | None = None, hand: HandModel | None = None,
        device: torch.device | str = "cpu",
    ) -> GraspEngine:  # fmt: skip
        """Load the shipped weights (``assets/checkpoints``) or those in ``checkpoint_dir``, with the default hand
        unless ``hand`` is given, onto ``device``."""
        from c2g_core.checkpoint import load_model

        directory = Path(checkpoint_dir) if checkpoint_dir is not None else DEFAULT_CHECKPOINT_DIR
        missing = [f for k, f in CHECKPOINT_FILES.items() if k != "param2mesh" and not (directory / f).is_file()]
        if missing:
            pickles = sorted(p.name for p in directory.glob("*") if p.suffix in (".pt", ".pth", ".ckpt", ".pkl"))
            hint = (f" The folder holds pickle checkpoints {pickles}, which c2g never loads: convert them once with "
                    "safetensors (`safetensors.torch.save_file(torch.load(PATH), OUT.safetensors)` in an environment "
                    "you trust) and keep the config beside them." if pickles else "")  # fmt: skip
            raise MissingWeightsError(
                f"no trained weights in '{directory}' (missing {missing}). Train them with `c2g train contact` and "
                "`c2g train grasp`, or pass --checkpoint DIR holding contact_cvae.safetensors and graspnet.safetensors."
                + hint
            )
        hand = hand if hand is not None else default_hand()
        cvae = load_model(directory / CHECKPOINT_FILES["contact"])
        grasp = load_model(directory / CHECKPOINT_FILES["grasp"], hand=hand)
        p2m_path = directory / CHECKPOINT_FILES["param2mesh"]
        p2m = load_model(p2m_path, hand=hand) if p2m_path.is_file() else None
        assert isinstance(cvae, ContactCVAE) and isinstance(grasp, GraspNet)
        return cls(hand, cvae, grasp, p2m if isinstance(p2m, Param2Mesh) else None,
                   latent_directions=load_latent_directions(directory), device=device,
                   training_codes=load_training_codes(directory / TRAINING_CODES_FILE),
                   conditional_prior=load_conditional_prior(directory / CONDITIONAL_PRIOR_FILE))

    def _tensor(self, array: np.ndarray) -> Tensor:
        """A float32 tensor of ``array`` on the engine's device."""
        return torch.as_tensor(np.asarray(array, dtype=np.float32)).to(self.device)

    def _params_to_device(self, params: HandParams) -> HandParams:
        fields = (getattr(params, n).float() for n in ("global_orient", "hand_pose", "transl"))
        return HandParams(*fields).to(self.device)

    # ------------------------------------------------------------------ per-object data
    def _prepare(self, obj: ObjectMesh) -> _ObjectCache:
        key = id(obj)
        if key in self._cache and self._cache[key][0] is obj:
            self._cache.move_to_end(key)
            return self._cache[key][1]
        points = self._tensor(np.array(obj.points))[None]  # a copy: the cache must not alias the mesh's arrays
        with torch.no_grad():
            cond = self.cvae.condition(points)
        normals = self._tensor(np.array(obj.normals))[None]
        sdf = build_sdf_grid(obj, resolution=self.sdf_resolution).to(self.device)
        entry = _ObjectCache(points=points, normals=normals, sdf=sdf, condition=cond)
        self._cache[key] = (obj, entry)
        while len(self._cache) > self._max_cached:
            self._cache.popitem(last=False)
        return entry

    @property
    def latent_dim(self) -> int:
        return self.cvae.latent_dim

    # ------------------------------------------------------------------ stage 1
    def resolve_prior(self, prior: LatentPriorChoice) -> LatentPrior:
        """The prior ``prior`` names with these weights ('auto': 'neighbours' where the codes carry their objects)."""
        return resolve_prior(prior, self.training_codes)

    def sample_latents(
        self, k: int, seed: int, prior: LatentPriorChoice = "standard", obj: ObjectMesh | None = None,
        neighbours: int | None = None,
    ) -> Float[np.ndarray, "k latent_dim"]:  # fmt: skip
        """Draw ``k`` latent codes from ``prior`` (default z ~ N(0, I), the paper's), deterministic for ``seed``;
        the 'neighbours' prior draws them for ``obj`` from its ``neighbours`` (default
        :data:`~c2g_core.networks.latent_prior.NEIGHBOUR_OBJECTS`) most similar training objects, the 'learned' prior
        from the fitted p(z | obj)."""
        prior = self.resolve_prior(prior)
        feature = None
        if prior in OBJECT_PRIORS and obj is not None:
            with self.lock:
                feature = self._prepare(obj).condition.global_feat[0].float().cpu().numpy()
        return sample_codes(prior, k, seed, self.latent_dim, self.training_codes, feature, neighbours,
                            self.conditional_prior)

    def encode_contact(self, obj: ObjectMesh, contact: Float[np.ndarray, "k num_points"]) -> np.ndarray:
        """Posterior mean z of contact maps given on the object's sampled points."""
        with self.lock, torch.no_grad():
            c = self._prepare(obj)
            contact_t = self._tensor(contact).reshape(-1, c.points.shape[1])
            mu, _ = self.cvae.encode(c.points.expand(len(contact_t), -1, -1), contact_t)
            return mu.cpu().numpy()

    def decode_contact(self, obj: ObjectMesh, z: Float[np.ndarray, "k latent_dim"]) -> np.ndarray:
        """Contact maps C′ (k, N) in [0, 1] on the object's sampled points for latent codes ``z``."""
        with self.lock, torch.no_grad():
            c = self._prepare(obj)
            z_t = self._tensor(z).reshape(-1, self.latent_dim)
            k = z_t.shape[0]
            cond = ConditionFeatures(c.condition.local.expand(k, -1, -1), c.condition.global_feat.expand(k, -1))
            return self.cvae.decode(cond, z_t).cpu().numpy()

    @staticmethod
    def interpolate(
        z_a: np.ndarray, z_b: np.ndarray, alphas: np.ndarray, method: Literal["linear", "slerp"] = "linear"
    ) -> np.ndarray:
        """Latent codes between ``z_a`` (α = 0) and ``z_b`` (α = 1)."""
        alphas = np.asarray(alphas, dtype=np.float64).reshape(-1)
        z_a, z_b = np.asarray(z_a, dtype=np.float64).reshape(-1), np.asarray(z_b, dtype=np.float64).reshape(-1)
        if method == "linear":
            out = (1 - alphas)[:, None] * z_a + alphas[:, None] * z_b
        elif method == "slerp":
            out = slerp(z_a, z_b, alphas)
        else:
            raise ValueError(f"unknown interpolation {method!r}; use 'linear' or 'slerp'")
        return out.astype(np.float32)

    # ------------------------------------------------------------------ stage 2
    def predict_grasp(self, obj: ObjectMesh, contact: Float[np.ndarray, "k num_points"]) -> GraspPrediction:
        """GraspNet's hand for each contact map (object frame)."""
        with self.lock, torch.no_grad():
            c = self._prepare(obj)
            contact_t = self._tensor(contact).reshape(-1, c.points.shape[1])
            pred = self.graspnet(c.points.expand(len(contact_t), -1, -1), contact_t)
            return GraspPrediction(params=pred.params.detach().cpu(), vertices=pred.vertices.cpu().numpy())

    @property
    def num_hypotheses(self) -> int:
        """Hands GraspNet predicts per contact map (1: the paper, the shipped weights)."""
        return int(self.graspnet.cfg.hypotheses)

    def predict_hypotheses(
        self, obj: ObjectMesh, contact: Float[np.ndarray, "k num_points"]
    ) -> tuple[GraspPrediction, np.ndarray]:
        """Every hand GraspNet predicts for each map (map-major: ``k * num_hypotheses`` hands) and, per map, the
        index of the one :meth:`predict_grasp` returns (lowest consistency + penetration against the map)."""
        with self.lock, torch.no_grad():
            c = self._prepare(obj)
            contact_t = self._tensor(contact).reshape(-1, c.points.shape[1])
            points = c.points.expand(len(contact_t), -1, -1)
            pred = self.graspnet.forward_all(points, contact_t)
            if self.num_hypotheses == 1:
                best = np.zeros(len(contact_t), dtype=np.int64)
            else:
                best = self.graspnet.hypothesis_scores(points, contact_t, pred).argmin(dim=1).cpu().numpy()
            vertices = pred.vertices.cpu().numpy()
            return GraspPrediction(params=pred.params.detach().cpu(), vertices=vertices), best

    def predict_param2mesh(self, obj: ObjectMesh, k: int, seed: int) -> GraspPrediction:
        """The Param2Mesh baseline: hands sampled directly from its latent space."""
        if self.param2mesh is None:
            raise RuntimeError("no Param2Mesh weights were loaded (param2mesh.safetensors)")
        with self.lock, torch.no_grad():
            c = self._prepare(obj)
            g = torch.Generator(self.device).manual_seed(int(seed))
            pred = self.param2mesh.sample(c.points, k, generator=g)
            return GraspPrediction(params=pred.params.detach().cpu(), vertices=pred.vertices.cpu().numpy())

    def hand_vertices(self, params: HandParams) -> np.ndarray:
        """Pose the engine's hand from absolute parameters."""
        p = self._params_to_device(params)
        with torch.no_grad():
            hp = self._hand.hand_pose_from_full(p.hand_pose)
            return self._hand(p.global_orient, hp, transl=p.transl).vertices.cpu().numpy()

    # ------------------------------------------------------------------ stage 3
    def refine(
        self, obj: ObjectMesh, contact: np.ndarray, params: HandParams,
        mode: Literal["pap", "global", "none"] | None = None, steps: int | None = None, record: bool = True,
        cfg: RefineConfig | None = None, on_step=None,
    ) -> RefineResult:  # fmt: skip
        """Refine GraspNet's hands against the contact maps they came from (see :func:`refine_grasp`).

        ``mode`` and ``steps``, when given, replace those of ``cfg`` (default :class:`RefineConfig`: PAP, 200 steps).
        """
        cfg = _with_overrides(cfg, mode, steps)
        with self.lock:
            c = self._prepare(obj)
            contact_t = self._tensor(contact).reshape(-1, c.points.shape[1])
            k = contact_t.shape[0]
            full = self._params_to_device(params)
            # The optimiser works on the hand's own pose parametrisation (PCA/mean handled by the model).
            hp = self._hand.hand_pose_from_full(full.hand_pose)
            start = HandParams(full.global_orient, hp, full.transl)
            pool = self.refine_pool(cfg.processes) if k > 1 and not record else None
            if pool is not None:
                try:
                    res = pool.refine(start, c.points.expand(k, -1, -1), contact_t, c.sdf, cfg, on_step=on_step,
                                      normals=c.normals.expand(k, -1, -1))  # fmt: skip
                except WorkerDiedError:
                    self._refine_pool = None
                    raise
            else:
                res = refine_grasp(self._hand, start, c.points.expand(k, -1, -1), contact_t, c.sdf, cfg,
                                   record=record, on_step=on_step, normals=c.normals.expand(k, -1, -1))  # fmt: skip
            out = res.params
            absolute = HandParams(out.global_orient.cpu(), self.hand.full_hand_pose(out.hand_pose.cpu()),
                                  out.transl.cpu())  # fmt: skip
            traj = res.trajectory
            if traj is not None:  # the recorded poses are absolute too
                t, b = traj.hand_pose.shape[:2]
                hp_abs = self.hand.full_hand_pose(torch.as_tensor(traj.hand_pose).reshape(t * b, -1))
                traj = dataclasses.replace(traj, hand_pose=hp_abs.reshape(t, b, 45).numpy())
            return dataclasses.replace(res, params=absolute, trajectory=traj, active_blocks=res.active_blocks.cpu(),
                                       diverged=res.diverged.cpu())  # fmt: skip

    # ------------------------------------------------------------------ everything
    def synthesize(
        self, obj: ObjectMesh, cfg: SamplingConfig | None = None, *, k: int | None = None, seed: int | None = None,
        mode: Literal["pap", "global", "none"] | None = None, steps: int | None = None, candidates: int | None = None,
        on_step=None,
    ) -> GraspResult:  # fmt: skip
        """Sample contact maps, predict a hand for each and refine them; numpy in, numpy out.

        ``cfg`` says how many grasps (``num_grasps``), the seed, the candidates per kept grasp and the refinement;
        the keywords, when given, replace its fields (``k`` is ``num_grasps``; ``mode`` and ``steps`` those of
        ``cfg.refine``). With ``candidates`` = M > 1 (default :data:`DEFAULT_CANDIDATES`), M·k hands are made and the
        best k kept, best first, ranked by :func:`c2g_core.refine.ranking.rank_grasps` (penetration volume under
        5 cm³, then the hold rate in ``cfg.rank_runs`` pybullet runs where ``cfg.rank_by`` resolves to
        "simulation", the default where pybullet is installed, then the grip loss; ``GraspResult.ranked_by`` says
        which). M = 1 is the paper's pipeline. ``on_step(step, params, terms)`` is called after every refinement
        step (e.g. for a progress bar).
        """
        cfg = cfg if cfg is not None else SamplingConfig()
        changes = {n: v for n, v in (("num_grasps", k), ("seed", seed), ("candidates", candidates)) if v is not None}
        cfg = dataclasses.replace(cfg, **changes, refine=_with_overrides(cfg.refine, mode, steps))
        k, seed, candidates = cfg.num_grasps, cfg.seed, cfg.candidates
        if k < 1:
            raise ValueError(f"num_grasps must be >= 1, got {k}")
        if candidates < 1:
            raise ValueError(f"candidates must be >= 1, got {candidates}")
        if cfg.rank_runs < 1:
            raise ValueError(f"rank_runs must be >= 1, got {cfg.rank_runs}")
        timings: dict[str, float] = {}
        t = time.perf_counter()
        prior = self.resolve_prior(cfg.prior)
        z = self.sample_latents(k * candidates, seed, prior, obj, cfg.neighbour_objects)
        contact = self.decode_contact(obj, z)
        timings["contact_s"] = time.perf_counter() - t
        t = time.perf_counter()
        pred = self.predict_grasp(obj, contact)
        timings["graspnet_s"] = time.perf_counter() - t
        t = time.perf_counter()
        res = self.refine(obj, contact, pred.params, record=False, cfg=cfg.refine, on_step=on_step)
        timings["refine_s"] = time.perf_counter() - t
        verts = self.hand_vertices(res.params)
        p = res.params.to_numpy()
        blocks, diverged = res.active_blocks.numpy(), res.diverged.numpy()
        ranked_by, rank_hold = None, None
        if candidates > 1:
            t = time.perf_counter()
            ranked_by = resolve_rank_by(cfg.rank_by)
            rank_cfg = RankConfig(by=ranked_by, perturb=dataclasses.replace(RANK_PERTURB, runs=cfg.rank_runs),
                                  workers=cfg.rank_workers)  # fmt: skip
            if ranked_by == "simulation":  # several seconds after the refinement's progress bar: say what runs
                log.info("ranking %d hands, those under 5 cm³ of penetration in %d pybullet runs each, to keep the "
                         "%d that hold best", len(verts), rank_cfg.perturb.runs, k)  # fmt: skip
            scores = score_grasps(self.hand, obj, verts, rank_cfg)
            keep = rank_grasps(scores)[:k]
            rank_hold = None if scores.hold_rate is None else scores.hold_rate[keep]
            verts, z, contact, blocks, diverged = verts[keep], z[keep], contact[keep], blocks[keep], diverged[keep]
            p = {name: v[keep] for name, v in p.items()}
            timings["rank_s"] = time.perf_counter() - t
        result = GraspResult(
            hand_verts=verts.astype(np.float32), hand_faces=self.hand.faces.numpy().astype(np.int64),
            global_orient=p["global_orient"], hand_pose=p["hand_pose"], transl=p["transl"],
            contact=contact.astype(np.float32), points=np.asarray(obj.points, dtype=np.float32), latents=z,
            refined_blocks=blocks, diverged=diverged, timings_s=timings, ranked_by=ranked_by, rank_hold_rate=rank_hold,
            prior=prior,
        )  # fmt: skip
        assert result.hand_verts.shape == (k, self.hand.num_verts, 3)
        assert result.contact.shape == (k, len(obj.points))
        return result
