"""PointNet encoder (Qi et al. 2017) as used by Contact2Grasp, batch- and point-count agnostic.

Shared per-point MLPs are ``nn.Linear`` layers on channel-last ``(batch, num_points, channels)`` tensors (on CPUs
this is markedly faster than ``Conv1d(k=1)``, especially under bf16 autocast). BatchNorm normalises over batch and
points together, exactly like ``BatchNorm1d`` on ``(B, C, N)``. No layer depends on the batch size or on ``N``.
"""

from __future__ import annotations

import dataclasses
from typing import Literal, NamedTuple

import torch
from jaxtyping import Float
from torch import Tensor, nn


@dataclasses.dataclass(frozen=True)
class PointNetEncoderConfig:
    """Widths and options of :class:`PointNetEncoder`."""

    in_channels: int = 3
    """Input channels per point; the first three are xyz, the rest (e.g. contact) bypass the input T-Net."""
    widths: tuple[int, ...] = (64, 128, 128, 256, 1024)
    """Output widths of the shared MLP layers; the first is the local feature, the last the global feature."""
    input_transform: bool = True
    """Learn a 3x3 input transform (T-Net) applied to xyz."""
    feature_transform: bool = False
    """Learn a k x k transform of the local features (k = widths[0])."""
    tnet_widths: tuple[int, ...] = (64, 128, 1024)
    """Shared MLP widths of the T-Nets (before max-pool)."""
    tnet_fc_widths: tuple[int, ...] = (512, 256)
    """Fully connected widths of the T-Nets (after max-pool)."""
    norm: Literal["batch", "none"] = "batch"
    """Normalisation after every hidden layer."""


class PointNetOutput(NamedTuple):
    """Features of a point cloud."""

    local: Float[Tensor, "batch num_points local_dim"]
    """Per-point local features (output of the first layer, after the feature transform)."""
    global_feat: Float[Tensor, "batch global_dim"]
    """Max-pooled global feature (last layer, no ReLU before the pool)."""
    input_transform: Float[Tensor, "batch 3 3"] | None
    """The learnt xyz transform (`xyz @ T`), if enabled."""
    feature_transform: Float[Tensor, "batch k k"] | None
    """The learnt feature transform, if enabled (regularise with `||T Tᵀ - I||²` if wanted)."""


class PointwiseNorm(nn.Module):
    """BatchNorm over every axis but the last (channel-last tensors of any rank >= 2)."""

    def __init__(self, channels: int) -> None:
        super().__init__()
        self.bn = nn.BatchNorm1d(channels)

    def forward(self, x: Tensor) -> Tensor:
        shape = x.shape
        return self.bn(x.reshape(-1, shape[-1])).reshape(shape)


def make_norm(kind: Literal["batch", "none"], channels: int) -> nn.Module:
    """Return the normalisation layer for channel-last features."""
    return PointwiseNorm(channels) if kind == "batch" else nn.Identity()


class SharedMLP(nn.Sequential):
    """Per-point Linear → norm → ReLU layers (the last layer's ReLU is optional)."""

    def __init__(
        self, in_dim: int, widths: tuple[int, ...], norm: Literal["batch", "none"], last_act: bool = True
    ) -> None:
        layers: list[nn.Module] = []
        for i, w in enumerate(widths):
            layers += [nn.Linear(in_dim, w), make_norm(norm, w)]
            if last_act or i < len(widths) - 1:
                layers.append(nn.ReLU(inplace=True))
            in_dim = w
        super().__init__(*layers)


class TNet(nn.Module):
    """Spatial transformer predicting a ``k x k`` matrix from a point set (identity at initialisation)."""

    def __init__(self, k: int, cfg: PointNetEncoderConfig) -> None:
        super().__init__()
        self.k = k
        self.mlp = SharedMLP(k, cfg.tnet_widths, cfg.norm)
        self.fc = SharedMLP(cfg.tnet_widths[-1], cfg.tnet_fc_widths, cfg.norm)
        self.out = nn.Linear(cfg.tnet_fc_widths[-1], k * k)
        nn.init.zeros_(self.out.weight)
        nn.init.zeros_(self.out.bias)

    def forward(self, x: Float[Tensor, "batch num_points k"]) -> Float[Tensor, "batch k k"]:
        g = self.mlp(x).amax(dim=1)  # (B, C)
        m = self.out(self.fc(g)).reshape(-1, self.k, self.k)
        return m + torch.eye(self.k, dtype=m.dtype, device=m.device)


class PointNetEncoder(nn.Module):
    """PointNet feature extractor: local per-point features plus a max-pooled global feature."""

    def __init__(self, cfg: PointNetEncoderConfig) -> None:
        super().__init__()
        if cfg.in_channels < 3 or len(cfg.widths) < 2:
            raise ValueError("PointNetEncoder needs >= 3 input channels and >= 2 layers")
        self.cfg = cfg
        self.stn = TNet(3, cfg) if cfg.input_transform else None
        self.first = SharedMLP(cfg.in_channels, cfg.widths[:1], cfg.norm)
        self.fstn = TNet(cfg.widths[0], cfg) if cfg.feature_transform else None
        self.rest = SharedMLP(cfg.widths[0], tuple(cfg.widths[1:]), cfg.norm, last_act=False)

    @property
    def local_dim(self) -> int:
        return self.cfg.widths[0]

    @property
    def global_dim(self) -> int:
        return self.cfg.widths[-1]

    def forward(self, x: Float[Tensor, "batch num_points channels"]) -> PointNetOutput:
        """Encode a batch of point clouds.

        Args:
            x: Points with ``in_channels`` channels (xyz first), channel-last.

        Returns:
            Local and global features and the learnt transforms.
        """
        if x.shape[-1] != self.cfg.in_channels:
            raise ValueError(f"expected {self.cfg.in_channels} channels, got {x.shape[-1]}")
        t_in = None
        if self.stn is not None:
            t_in = self.stn(x[..., :3])
            xyz = torch.bmm(x[..., :3], t_in.to(x.dtype))
            x = torch.cat([xyz, x[..., 3:]], dim=-1) if x.shape[-1] > 3 else xyz
        local = self.first(x)  # (B, N, 64)
        t_feat = None
        if self.fstn is not None:
            t_feat = self.fstn(local)
            local = torch.bmm(local, t_feat.to(local.dtype))
        g = self.rest(local).amax(dim=1)  # (B, 1024)
        return PointNetOutput(local=local, global_feat=g, input_transform=t_in, feature_transform=t_feat)
