"""Param2Mesh: the paper's end-to-end CVAE baseline over hand parameters (the paper's ablation, Table 2)."""

from __future__ import annotations

import dataclasses
from typing import NamedTuple

import torch
from jaxtyping import Float
from torch import Tensor, nn

from c2g_core.hand.model import HandModel
from c2g_core.losses.kl import kl_to_standard_normal
from c2g_core.networks.graspnet import grasp_metrics, hand_reconstruction_terms
from c2g_core.networks.hand_head import (
    HandConditionedModule,
    HandPrediction,
    full_precision,
    hand_from_rot6d,
    init_rot6d_head,
    params_to_rotmats,
)
from c2g_core.networks.pointnet import PointNetEncoder, PointNetEncoderConfig
from c2g_core.structs import GraspSample


@dataclasses.dataclass(frozen=True)
class Param2MeshLossWeights:
    """Weights of the Param2Mesh loss (the reconstruction terms of GraspNet plus KL)."""

    vertex: float = 35.0
    """Vertex reconstruction (mean per-vertex distance)."""
    transl: float = 0.1
    """Translation L1."""
    pose: float = 0.1
    """Geodesic rotation loss."""
    kl: float = 2e-3
    """KL weight (the official code's kl_coef)."""


@dataclasses.dataclass(frozen=True)
class Param2MeshConfig:
    """Architecture and loss of :class:`Param2Mesh`."""

    latent_dim: int = 64
    """Size of z."""
    object_encoder: PointNetEncoderConfig = PointNetEncoderConfig(
        in_channels=3, input_transform=True, feature_transform=True
    )
    """PointNet on the object cloud; only its global feature is used."""
    hidden: int = 512
    """Width of the residual blocks."""
    weights: Param2MeshLossWeights = Param2MeshLossWeights()
    """Loss weights."""


class ResBlock(nn.Module):
    """fc → BN → LeakyReLU → fc → BN, plus a (projected) skip, then LeakyReLU (the official baseline's block)."""

    def __init__(self, d_in: int, d_out: int) -> None:
        super().__init__()
        self.fc1, self.bn1 = nn.Linear(d_in, d_out), nn.BatchNorm1d(d_out)
        self.fc2, self.bn2 = nn.Linear(d_out, d_out), nn.BatchNorm1d(d_out)
        self.skip = nn.Identity() if d_in == d_out else nn.Sequential(nn.Linear(d_in, d_out), nn.LeakyReLU(0.2))
        self.act = nn.LeakyReLU(0.2)

    def forward(self, x: Tensor) -> Tensor:
        h = self.bn2(self.fc2(self.act(self.bn1(self.fc1(x)))))
        return self.act(h + self.skip(x))


class Param2MeshOutput(NamedTuple):
    """Output of :meth:`Param2Mesh.forward`."""

    hand: HandPrediction
    mu: Float[Tensor, "batch latent_dim"]
    std: Float[Tensor, "batch latent_dim"]


class Param2Mesh(HandConditionedModule):
    """CVAE whose encoder sees the hand parameters (16 rotations + translation) with the object's global feature."""

    def __init__(self, cfg: Param2MeshConfig, hand: HandModel) -> None:
        super().__init__(hand)
        if cfg.object_encoder.in_channels != 3:
            raise ValueError("Param2Mesh's object encoder takes xyz (3 channels)")
        self.cfg = cfg
        self.object_encoder = PointNetEncoder(cfg.object_encoder)
        g, h, z = self.object_encoder.global_dim, cfg.hidden, cfg.latent_dim
        d_in = g + 16 * 9 + 3
        self.enc_norm = nn.BatchNorm1d(d_in)
        self.enc1 = ResBlock(d_in, h)
        self.enc2 = ResBlock(d_in + h, h)
        self.to_mu = nn.Linear(h, z)
        self.to_std = nn.Linear(h, z)
        self.dec1 = ResBlock(z + g, h)
        self.dec2 = ResBlock(z + g + h, h)
        self.rot_head = nn.Linear(h, 16 * 6)
        self.transl_head = nn.Linear(h, 3)
        init_rot6d_head(self.rot_head)
        nn.init.normal_(self.transl_head.weight, std=1e-3)
        nn.init.zeros_(self.transl_head.bias)

    @property
    def latent_dim(self) -> int:
        return self.cfg.latent_dim

    def object_feature(self, points: Float[Tensor, "batch num_points 3"]) -> Float[Tensor, "batch global_dim"]:
        """Global feature of the object cloud (cache it to decode many z)."""
        return self.object_encoder(points).global_feat

    def encode(
        self,
        points: Float[Tensor, "batch num_points 3"] | Float[Tensor, "batch global_dim"],
        rotmats: Float[Tensor, "batch 16 3 3"],
        transl: Float[Tensor, "batch 3"],
    ) -> tuple[Tensor, Tensor]:
        """Posterior q(z | object, hand): ``(mu, std)``."""
        obj = self.object_feature(points) if points.ndim == 3 else points
        x0 = torch.cat([obj, rotmats.reshape(-1, 144).to(obj.dtype), transl.to(obj.dtype)], dim=-1)
        x0 = self.enc_norm(x0)
        h = self.enc2(torch.cat([x0, self.enc1(x0)], dim=-1))
        return self.to_mu(h).float(), nn.functional.softplus(self.to_std(h).float()) + 1e-6

    def decode(
        self,
        points: Float[Tensor, "batch num_points 3"] | Float[Tensor, "batch global_dim"],
        z: Float[Tensor, "batch latent_dim"],
    ) -> HandPrediction:
        """Decode z (with the object cloud, or its cached global feature) to a hand."""
        obj = self.object_feature(points) if points.ndim == 3 else points
        x0 = torch.cat([z.to(obj.dtype), obj], dim=-1)
        h = self.dec2(torch.cat([x0, self.dec1(x0)], dim=-1))
        return hand_from_rot6d(self.hand, self.rot_head(h), self.transl_head(h))

    def sample(
        self,
        points: Float[Tensor, "batch num_points 3"],
        num_samples: int,
        generator: torch.Generator | None = None,
    ) -> HandPrediction:
        """Draw ``num_samples`` hands per cloud (z ~ N(0, I)); the batch axis of the result is ``batch * num_samples``
        (sample-major within each cloud)."""
        obj = self.object_feature(points).repeat_interleave(num_samples, 0)
        z = torch.randn(obj.shape[0], self.latent_dim, generator=generator, device=obj.device)
        return self.decode(obj, z)

    def forward(
        self,
        points: Float[Tensor, "batch num_points 3"],
        rotmats: Float[Tensor, "batch 16 3 3"],
        transl: Float[Tensor, "batch 3"],
    ) -> Param2MeshOutput:
        """Reconstruct the hand through a reparameterised posterior sample."""
        obj = self.object_feature(points)
        mu, std = self.encode(obj, rotmats, transl)
        z = mu + std * torch.randn_like(std)
        return Param2MeshOutput(hand=self.decode(obj, z), mu=mu, std=std)

    def loss_dict(self, batch: GraspSample) -> dict[str, Tensor]:
        """Per-sample unweighted terms ``vertex``, ``transl``, ``pose``, ``kl``."""
        rot = params_to_rotmats(batch.global_orient, batch.hand_pose)
        out = self(batch.points, rot, batch.transl)
        with full_precision(batch.points.device):
            terms = hand_reconstruction_terms(self.hand, out.hand, batch, "l2")
            terms["kl"] = kl_to_standard_normal(out.mu, out.std)
        return terms

    def loss_weights(self) -> dict[str, float]:
        """Weights of the terms of :meth:`loss_dict`."""
        return dataclasses.asdict(self.cfg.weights)

    @torch.no_grad()
    def metrics_dict(self, batch: GraspSample) -> dict[str, Tensor]:
        """Validation metrics of the posterior-mean reconstruction (as :meth:`GraspNet.metrics_dict`)."""
        rot = params_to_rotmats(batch.global_orient, batch.hand_pose)
        obj = self.object_feature(batch.points)
        mu, _ = self.encode(obj, rot, batch.transl)
        pred = self.decode(obj, mu)
        with full_precision(batch.points.device):
            return grasp_metrics(self.hand, pred, batch)
