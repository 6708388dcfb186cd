"""GraspNet (stage 2): object cloud + contact map → hand pose and mesh (paper §3.2)."""

from __future__ import annotations

import dataclasses
from typing import Literal

import torch
from jaxtyping import Float
from torch import Tensor, nn

from c2g_core.geometry.nn import nearest_points
from c2g_core.hand.model import HandModel
from c2g_core.hand.topology import PART_NAMES
from c2g_core.losses.anatomy import joint_limit_loss
from c2g_core.losses.consistency import contact_consistency_loss
from c2g_core.losses.grip import grip_loss
from c2g_core.losses.hand_depth import hand_depth_loss
from c2g_core.losses.penetration import penetration_loss
from c2g_core.losses.reconstruction import geodesic_rotation_loss, translation_loss, vertex_loss
from c2g_core.losses.touch import part_touch_loss
from c2g_core.networks.contact_frame import ContactFrame, contact_frame
from c2g_core.networks.hand_head import (
    HandConditionedModule,
    HandPrediction,
    full_precision,
    hand_from_rot6d,
    init_rot6d_head,
    params_to_rotmats,
)
from c2g_core.networks.pointnet import PointNetEncoder, PointNetEncoderConfig, make_norm
from c2g_core.structs import GraspSample, HandParams


@dataclasses.dataclass(frozen=True)
class GraspLossWeights:
    """Weights of the GraspNet loss (paper λ)."""

    vertex: float = 35.0
    """λ_v, vertex reconstruction."""
    transl: float = 0.1
    """λ_t, translation L1."""
    pose: float = 0.1
    """λ_p, geodesic rotation loss over the 16 joints."""
    penetration: float = 5.0
    """λ_ptr, object points inside the hand."""
    consistency: float = 0.05
    """λ_cst, ||C' - C''||²."""
    joint_limit: float = 0.0
    """Anatomical joint-limit penalty (not in the paper; logged, off by default)."""
    grip: float = 0.0
    """Grip loss of the predicted hand's contacts (`c2g_core.losses.grip`; not in the paper; off by default, and
    then not computed)."""
    hand_depth: float = 0.0
    """Weight of the hand depth loss (`c2g_core.losses.hand_depth`), the summed depth of the hand's vertices
    inside the object (not in the paper; off by default, and then not computed)."""
    touch: float = 0.0
    """Weight of the part touch loss (`c2g_core.losses.touch`): how much farther than the GT hand's the parts
    that touch the object in the GT grasp are (not in the paper; off by default, and then not computed)."""


@dataclasses.dataclass(frozen=True)
class GraspNetConfig:
    """Architecture and loss of :class:`GraspNet` (defaults: the paper where it says, the official code otherwise)."""

    encoder: PointNetEncoderConfig = PointNetEncoderConfig(in_channels=4, input_transform=True, feature_transform=True)
    """PointNet on (xyz, contact)."""
    hidden_widths: tuple[int, ...] = (1024, 512, 256, 128)
    """The four hidden layers of the regression MLP (widths not given by the paper)."""
    norm: Literal["batch", "none"] = "batch"
    """Normalisation in the MLP."""
    vertex_form: Literal["l2", "mse"] = "l2"
    """Vertex loss: mean per-vertex Euclidean distance ("l2", the paper) or mean squared error."""
    penetration_form: Literal["paper", "code"] = "paper"
    """Penetration loss: mean distance over interior points ("paper") or their sum of squares ("code")."""
    consistency_vertices: Literal["prior", "all"] = "prior"
    """C'' measured to the hand's contact-prone prior vertices (the paper) or to all vertices (the code)."""
    consistency_reduction: Literal["sum", "mean"] = "sum"
    """Reduction of the squared C' - C'' difference over points."""
    frame: Literal["object", "contact"] = "object"
    """Coordinates the network works in: the object frame (the paper), or a frame built from the points and the
    contact map (`c2g_core.networks.contact_frame`), which makes the prediction rotation- and translation-
    equivariant by construction instead of by SO(3) augmentation (far fewer samples and steps)."""
    weights: GraspLossWeights = GraspLossWeights()
    """Loss weights."""
    hypotheses: int = 1
    """Hands predicted per contact map (1: the paper). With more, training is winner-takes-all over the weighted
    reconstruction loss (multiple-choice learning: each hypothesis can specialise in some of the grasps a map allows
    instead of all regressing to their average), and the forward pass returns, per map, the hypothesis with the
    lowest weighted consistency + penetration loss against the input map, which needs no GT."""
    wta_relax: float = 0.05
    """Share of each reconstruction term spread evenly over all hypotheses (relaxed winner-takes-all, so that no
    hypothesis stops learning); used only when `hypotheses` > 1."""


def gt_hand(hand: HandModel, batch: GraspSample) -> tuple[Tensor, Tensor]:
    """GT local rotations and vertices of a batch (vertices re-posed from the parameters if the counts differ)."""
    rot = params_to_rotmats(batch.global_orient, batch.hand_pose)
    verts = batch.hand_verts
    if verts.ndim != 3 or verts.shape[1] != hand.num_verts:
        verts = hand.forward_rotmats(rot, transl=batch.transl.float()).vertices
    return rot, verts.float()


def hand_reconstruction_terms(
    hand: HandModel, pred: HandPrediction, batch: GraspSample, vertex_form: Literal["l2", "mse"]
) -> dict[str, Tensor]:
    """Per-sample ``vertex``, ``transl`` and ``pose`` losses of a prediction against a GT batch."""
    gt_rot, gt_verts = gt_hand(hand, batch)
    return {
        "vertex": vertex_loss(pred.vertices, gt_verts, vertex_form),
        "transl": translation_loss(pred.params.transl, batch.transl),
        "pose": geodesic_rotation_loss(pred.rotmats, gt_rot),
    }


class GraspNet(HandConditionedModule):
    """Stage 2: regress 16 6-D joint rotations and a translation from (object, contact), posed by ``hand``."""

    def __init__(self, cfg: GraspNetConfig, hand: HandModel) -> None:
        super().__init__(hand)
        if cfg.encoder.in_channels != 4:
            raise ValueError("GraspNet's encoder takes xyz + contact (4 channels)")
        self.cfg = cfg
        self.encoder = PointNetEncoder(cfg.encoder)
        layers: list[nn.Module] = []
        d = self.encoder.global_dim
        for w in cfg.hidden_widths:
            layers += [nn.Linear(d, w), make_norm(cfg.norm, w), nn.ReLU(inplace=True)]
            d = w
        self.mlp = nn.Sequential(*layers)
        if cfg.hypotheses < 1:
            raise ValueError(f"GraspNetConfig.hypotheses must be at least 1, got {cfg.hypotheses}")
        self.rot_head = nn.Linear(d, cfg.hypotheses * 16 * 6)
        self.transl_head = nn.Linear(d, cfg.hypotheses * 3)
        init_rot6d_head(self.rot_head, 16 * cfg.hypotheses)
        nn.init.normal_(self.transl_head.weight, std=1e-3)
        nn.init.zeros_(self.transl_head.bias)

    def forward_all(
        self, points: Float[Tensor, "batch num_points 3"], contact: Float[Tensor, "batch num_points"]
    ) -> HandPrediction:
        """Every hypothesis for each (object cloud, contact map): ``batch · hypotheses`` hands, map-major (hand
        ``b · hypotheses + m`` is hypothesis ``m`` of map ``b``)."""
        m = self.cfg.hypotheses
        frame = contact_frame(points, contact) if self.cfg.frame == "contact" else None
        xyz = points if frame is None else frame.to_local(points)
        x = torch.cat([xyz, contact[..., None].to(points.dtype)], dim=-1)
        h = self.mlp(self.encoder(x).global_feat)
        b = h.shape[0]
        if frame is not None and m > 1:
            frame = ContactFrame(frame.rot.repeat_interleave(m, 0), frame.origin.repeat_interleave(m, 0))
        return hand_from_rot6d(self.hand, self.rot_head(h).reshape(b * m, 96), self.transl_head(h).reshape(b * m, 3),
                               frame)  # fmt: skip

    def forward(
        self, points: Float[Tensor, "batch num_points 3"], contact: Float[Tensor, "batch num_points"]
    ) -> HandPrediction:
        """Predict a hand for each (object cloud, contact map).

        Args:
            points: Object points, object frame, metres.
            contact: Contact map C' in ``[0, 1]`` (GT, reconstructed or generated).

        Returns:
            Parameters, rotations and the posed mesh of ``self.hand`` (with several hypotheses, the one chosen by
            :meth:`hypothesis_scores`).
        """
        pred = self.forward_all(points, contact)
        m = self.cfg.hypotheses
        if m == 1:
            return pred
        with torch.no_grad():
            best = self.hypothesis_scores(points, contact, pred).argmin(dim=1)
        return take_hands(pred, torch.arange(len(best), device=best.device) * m + best)

    @torch.no_grad()
    def hypothesis_scores(
        self, points: Float[Tensor, "batch num_points 3"], contact: Float[Tensor, "batch num_points"],
        pred: HandPrediction,
    ) -> Float[Tensor, "batch hypotheses"]:  # fmt: skip
        """λ_cst·L_cst + λ_ptr·L_ptr of each hypothesis of :meth:`forward_all` against its input map (lower is
        better)."""
        m = self.cfg.hypotheses
        with full_precision(points.device):
            terms = self._map_terms(points.repeat_interleave(m, 0), contact.repeat_interleave(m, 0), pred.vertices)
        w = self.cfg.weights
        return (w.consistency * terms["consistency"] + w.penetration * terms["penetration"]).reshape(-1, m)

    @property
    def _contact_ids(self) -> Tensor | None:
        """The hand vertices C'' is measured to (the prior vertices, or None for all)."""
        return self.hand.prior_ids if self.cfg.consistency_vertices == "prior" else None

    def _map_terms(self, points: Tensor, contact: Tensor, hand_verts: Tensor) -> dict[str, Tensor]:
        """Per-hand penetration and consistency against the input map (need no GT; float32)."""
        ids = self._contact_ids
        return {
            "penetration": penetration_loss(points, hand_verts, self.hand.faces, self.cfg.penetration_form),
            "consistency": contact_consistency_loss(
                contact, points, hand_verts, ids, reduction=self.cfg.consistency_reduction,
                fast_search=True,  # exact: C'' is zero past the noise floor's distance anyway
            ),
        }  # fmt: skip

    def loss_dict(self, batch: GraspSample) -> dict[str, Tensor]:
        """Per-sample unweighted terms; ``batch.contact`` is the input map C' (GT or reconstructed).

        With several hypotheses, each reconstruction term is the winner's (the hypothesis with the lowest weighted
        reconstruction loss) blended with the mean over hypotheses by ``wta_relax``; the other terms are the
        winner's."""
        pred = self.forward_all(batch.points, batch.contact)
        with full_precision(batch.points.device):
            if self.cfg.hypotheses == 1:
                terms = hand_reconstruction_terms(self.hand, pred, batch, self.cfg.vertex_form)
            else:
                terms, pred = self._winner_takes_all(pred, batch)
            terms.update(self._map_terms(batch.points, batch.contact, pred.vertices))
            terms["joint_limit"] = joint_limit_loss(self.hand, pred.params.hand_pose)
            if self.cfg.weights.grip > 0:
                terms["grip"] = grip_loss(batch.points, batch.normals, pred.vertices, self._contact_ids,
                                          fast_search=True)  # fmt: skip
            if self.cfg.weights.hand_depth > 0:
                terms["hand_depth"] = hand_depth_loss(batch.points, batch.normals, pred.vertices)
            if self.cfg.weights.touch > 0:
                terms["touch"] = part_touch_loss(batch.points, batch.normals, pred.vertices,
                                                 gt_hand(self.hand, batch)[1], self.hand.parts, len(PART_NAMES))
        return terms

    def _winner_takes_all(self, pred: HandPrediction, batch: GraspSample) -> tuple[dict[str, Tensor], HandPrediction]:
        """Reconstruction terms of the winning hypotheses (relaxed by ``wta_relax``) and the winners."""
        m = self.cfg.hypotheses
        gt_rot, gt_verts = gt_hand(self.hand, batch)
        every = {
            "vertex": vertex_loss(pred.vertices, gt_verts.repeat_interleave(m, 0), self.cfg.vertex_form),
            "transl": translation_loss(pred.params.transl, batch.transl.repeat_interleave(m, 0)),
            "pose": geodesic_rotation_loss(pred.rotmats, gt_rot.repeat_interleave(m, 0)),
        }
        every = {k: v.reshape(-1, m) for k, v in every.items()}
        w = self.cfg.weights
        best = (w.vertex * every["vertex"] + w.transl * every["transl"] + w.pose * every["pose"]).argmin(1)
        relax = self.cfg.wta_relax
        terms = {k: (1 - relax) * v.gather(1, best[:, None])[:, 0] + relax * v.mean(1) for k, v in every.items()}
        return terms, take_hands(pred, torch.arange(len(best), device=best.device) * m + best)

    def loss_weights(self) -> dict[str, float]:
        """Weights of the terms of :meth:`loss_dict` (the grip, hand depth and touch terms only when weighted)."""
        w = dataclasses.asdict(self.cfg.weights)
        return {k: v for k, v in w.items() if v > 0 or k not in ("grip", "hand_depth", "touch")}

    @torch.no_grad()
    def metrics_dict(self, batch: GraspSample) -> dict[str, Tensor]:
        """Validation metrics per sample: vertex error (cm), translation error (cm), rotation error (deg),
        penetration (paper form, cm) and whether the hand touches the object (a point within 5 mm)."""
        pred = self(batch.points, batch.contact)
        with full_precision(batch.points.device):
            return grasp_metrics(self.hand, pred, batch)


def take_hands(pred: HandPrediction, index: Tensor) -> HandPrediction:
    """The hands ``index`` of a prediction (every field indexed along the batch)."""
    p = pred.params
    return HandPrediction(
        params=HandParams(p.global_orient[index], p.hand_pose[index], p.transl[index]),
        rotmats=pred.rotmats[index], vertices=pred.vertices[index], joints=pred.joints[index],
    )  # fmt: skip


def grasp_metrics(hand: HandModel, pred: HandPrediction, batch: GraspSample) -> dict[str, Tensor]:
    """Per-sample validation metrics of a hand prediction (see :meth:`GraspNet.metrics_dict`)."""
    terms = hand_reconstruction_terms(hand, pred, batch, "l2")
    pen = penetration_loss(batch.points, pred.vertices, hand.faces, "paper")
    d = nearest_points(pred.vertices.float(), batch.points.float()).dists.amin(-1)
    return {
        "vertex_err_cm": 100 * terms["vertex"],
        "transl_err_cm": 100 * torch.linalg.vector_norm(pred.params.transl - batch.transl.float(), dim=-1),
        "rot_err_deg": torch.rad2deg(terms["pose"]),
        "penetration_cm": 100 * pen,
        "touch_rate": (d < 0.005).float(),
    }
