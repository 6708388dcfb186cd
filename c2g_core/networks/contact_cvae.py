"""ContactCVAE (stage 1): a conditional VAE over per-point contact maps of an object (paper §3.1)."""

from __future__ import annotations

import dataclasses
from typing import Literal, NamedTuple

import torch
from jaxtyping import Float
from torch import Tensor, nn

from c2g_core.losses.contact import contact_bce_loss, contact_dice_loss
from c2g_core.losses.kl import kl_to_standard_normal
from c2g_core.networks.hand_head import full_precision
from c2g_core.networks.pointnet import PointNetEncoder, PointNetEncoderConfig, SharedMLP, make_norm
from c2g_core.structs import GraspSample


@dataclasses.dataclass(frozen=True)
class ContactLossWeights:
    """Weights of the ContactCVAE loss (paper γ0, γ1, γ2)."""

    bce: float = 0.5
    """γ0, binary cross-entropy."""
    dice: float = 0.5
    """γ1, Dice."""
    kl: float = 1e-3
    """γ2, KL divergence to N(0, I)."""


@dataclasses.dataclass(frozen=True)
class ContactCVAEConfig:
    """Architecture and loss of :class:`ContactCVAE` (defaults: the paper)."""

    latent_dim: int = 64
    """Size of z."""
    condition_encoder: PointNetEncoderConfig = PointNetEncoderConfig(
        in_channels=3, input_transform=True, feature_transform=True
    )
    """E_c: PointNet on the object cloud (xyz)."""
    posterior_encoder: PointNetEncoderConfig = PointNetEncoderConfig(
        in_channels=4, input_transform=True, feature_transform=True
    )
    """E_e: PointNet on (xyz, contact); its global feature gives μ and σ (training only)."""
    decoder_widths: tuple[int, ...] = (512, 256, 128)
    """Hidden widths of the per-point decoder D on [global, local, z] (then a 1-channel logit)."""
    decoder_norm: Literal["batch", "none"] = "batch"
    """Normalisation in the decoder's hidden layers."""
    contact_threshold: float = 0.4
    """GT maps are binarised at this value for BCE/Dice targets and the validation metrics."""
    dice_form: Literal["paper", "code"] = "paper"
    """Dice formula: the paper's 1 - 2Σyŷ/(Σy+Σŷ) or the official code's (smooth 1e-3, p = 2)."""
    weights: ContactLossWeights = ContactLossWeights()
    """Loss weights."""


class ConditionFeatures(NamedTuple):
    """Cached output of the condition encoder (reuse it to decode many z for one object)."""

    local: Float[Tensor, "batch num_points local_dim"]
    global_feat: Float[Tensor, "batch global_dim"]


class ContactCVAEOutput(NamedTuple):
    """Output of :meth:`ContactCVAE.forward`."""

    contact: Float[Tensor, "batch num_points"]
    """Predicted contact probabilities."""
    logits: Float[Tensor, "batch num_points"]
    mu: Float[Tensor, "batch latent_dim"]
    std: Float[Tensor, "batch latent_dim"]
    z: Float[Tensor, "batch latent_dim"]


class ContactDecoder(nn.Module):
    """Per-point shared MLP on ``[global, local, z]`` → contact logit.

    The first layer is evaluated as ``W_l·local + (W_g·global + W_z·z)``: exactly a Linear on the concatenation,
    but the per-object part is computed once per sample instead of once per point.
    """

    def __init__(self, local_dim: int, global_dim: int, latent_dim: int, cfg: ContactCVAEConfig) -> None:
        super().__init__()
        widths = cfg.decoder_widths
        self.local_in = nn.Linear(local_dim, widths[0])
        self.object_in = nn.Linear(global_dim + latent_dim, widths[0], bias=False)
        self.norm0 = make_norm(cfg.decoder_norm, widths[0])
        self.mlp = SharedMLP(widths[0], tuple(widths[1:]), cfg.decoder_norm) if len(widths) > 1 else nn.Identity()
        self.out = nn.Linear(widths[-1], 1)

    def forward(self, cond: ConditionFeatures, z: Float[Tensor, "batch latent_dim"]) -> Tensor:
        obj = self.object_in(torch.cat([cond.global_feat, z.to(cond.global_feat.dtype)], dim=-1))  # (B, H)
        h = torch.relu(self.norm0(self.local_in(cond.local) + obj[:, None, :]))  # (B, N, H)
        return self.out(self.mlp(h))[..., 0]  # (B, N)


class ContactCVAE(nn.Module):
    """Stage 1: learns p(contact | object) with a CVAE; decodes any z to a per-point contact map."""

    def __init__(self, cfg: ContactCVAEConfig) -> None:
        super().__init__()
        if cfg.condition_encoder.in_channels != 3 or cfg.posterior_encoder.in_channels != 4:
            raise ValueError("the condition encoder takes xyz (3 channels), the posterior encoder xyz + contact (4)")
        self.cfg = cfg
        self.condition_encoder = PointNetEncoder(cfg.condition_encoder)
        self.posterior_encoder = PointNetEncoder(cfg.posterior_encoder)
        g = self.posterior_encoder.global_dim
        self.to_mu = nn.Linear(g, cfg.latent_dim)
        self.to_std = nn.Linear(g, cfg.latent_dim)
        self.decoder = ContactDecoder(
            self.condition_encoder.local_dim, self.condition_encoder.global_dim, cfg.latent_dim, cfg
        )

    @property
    def latent_dim(self) -> int:
        return self.cfg.latent_dim

    # ------------------------------------------------------------------ parts
    def condition(self, points: Float[Tensor, "batch num_points 3"]) -> ConditionFeatures:
        """Run E_c on an object cloud; pass the result to :meth:`decode` to decode many z cheaply."""
        f = self.condition_encoder(points)
        return ConditionFeatures(local=f.local, global_feat=f.global_feat)

    def encode(
        self, points: Float[Tensor, "batch num_points 3"], contact: Float[Tensor, "batch num_points"]
    ) -> tuple[Float[Tensor, "batch latent_dim"], Float[Tensor, "batch latent_dim"]]:
        """Posterior q(z | object, contact): return ``(mu, std)``, std = softplus(·) > 0."""
        g = self.posterior_encoder(torch.cat([points, contact[..., None].to(points.dtype)], dim=-1)).global_feat
        mu = self.to_mu(g).float()
        std = nn.functional.softplus(self.to_std(g).float()) + 1e-6
        return mu, std

    def decode_logits(
        self, points: Float[Tensor, "batch num_points 3"] | ConditionFeatures, z: Float[Tensor, "batch latent_dim"]
    ) -> Float[Tensor, "batch num_points"]:
        """Like :meth:`decode`, but return pre-sigmoid logits."""
        cond = points if isinstance(points, ConditionFeatures) else self.condition(points)
        return self.decoder(cond, z).float()

    def decode(
        self, points: Float[Tensor, "batch num_points 3"] | ConditionFeatures, z: Float[Tensor, "batch latent_dim"]
    ) -> Float[Tensor, "batch num_points"]:
        """Decode latent codes to contact probabilities.

        Args:
            points: Object clouds (object frame, metres), or the cached :meth:`condition` of them.
            z: One latent code per cloud.

        Returns:
            Contact probability per point.
        """
        return torch.sigmoid(self.decode_logits(points, z))

    def sample(
        self,
        points: Float[Tensor, "batch num_points 3"] | ConditionFeatures,
        num_samples: int,
        generator: torch.Generator | None = None,
        temperature: float = 1.0,
    ) -> Float[Tensor, "batch num_samples num_points"]:
        """Draw ``num_samples`` contact maps per cloud with z ~ N(0, τ² I), τ = ``temperature`` (1: the prior;
        ``generator`` on the model's device)."""
        cond = points if isinstance(points, ConditionFeatures) else self.condition(points)
        b, n = cond.local.shape[:2]
        dev = cond.local.device
        z = temperature * torch.randn(b * num_samples, self.latent_dim, generator=generator, device=dev)
        rep = ConditionFeatures(
            local=cond.local.repeat_interleave(num_samples, 0),
            global_feat=cond.global_feat.repeat_interleave(num_samples, 0),
        )
        return self.decode(rep, z).reshape(b, num_samples, n)

    def reconstruct(
        self,
        points: Float[Tensor, "batch num_points 3"],
        contact: Float[Tensor, "batch num_points"],
        use_mean: bool = True,
        generator: torch.Generator | None = None,
    ) -> Float[Tensor, "batch num_points"]:
        """Encode a GT map and decode it again (posterior mean, or a posterior sample)."""
        mu, std = self.encode(points, contact)
        z = mu if use_mean else mu + std * torch.randn(mu.shape, generator=generator, device=mu.device)
        return self.decode(points, z)

    # ------------------------------------------------------------------ training interface
    def forward(
        self, points: Float[Tensor, "batch num_points 3"], contact: Float[Tensor, "batch num_points"]
    ) -> ContactCVAEOutput:
        """Reconstruct ``contact`` through a reparameterised posterior sample."""
        mu, std = self.encode(points, contact)
        z = mu + std * torch.randn_like(std)
        logits = self.decode_logits(points, z)
        return ContactCVAEOutput(contact=torch.sigmoid(logits), logits=logits, mu=mu, std=std, z=z)

    def loss_dict(self, batch: GraspSample) -> dict[str, Tensor]:
        """Per-sample unweighted loss terms ``bce``, ``dice``, ``kl`` (combine with :meth:`loss_weights`)."""
        out = self(batch.points, batch.contact)
        with full_precision(batch.points.device):
            thr = self.cfg.contact_threshold
            return {
                "bce": contact_bce_loss(out.logits, batch.contact, thr),
                "dice": contact_dice_loss(out.contact, batch.contact, thr, self.cfg.dice_form),
                "kl": kl_to_standard_normal(out.mu, out.std),
            }

    def loss_weights(self) -> dict[str, float]:
        """Weights of the terms of :meth:`loss_dict`."""
        return dataclasses.asdict(self.cfg.weights)

    @torch.no_grad()
    def metrics_dict(self, batch: GraspSample, generator: torch.Generator | None = None) -> dict[str, Tensor]:
        """Validation metrics per sample: hard Dice/IoU of the posterior-mean reconstruction and of a prior sample.

        Predictions are binarised at 0.5, GT at ``contact_threshold``.
        """
        gt = batch.contact >= self.cfg.contact_threshold
        cond = self.condition(batch.points)
        mu, _ = self.encode(batch.points, batch.contact)
        rec = self.decode(cond, mu) >= 0.5
        smp = self.sample(cond, 1, generator)[:, 0] >= 0.5
        out: dict[str, Tensor] = {}
        for name, pred in (("rec", rec), ("sample", smp)):
            inter = (pred & gt).sum(-1).float()
            union = (pred | gt).sum(-1).float()
            size = pred.sum(-1).float() + gt.sum(-1).float()
            out[f"{name}_dice"] = (2 * inter + 1e-4) / (size + 1e-4)
            out[f"{name}_iou"] = (inter + 1e-4) / (union + 1e-4)
        return out

    def param_groups(self) -> list[dict]:
        """Parameter groups for the optimiser."""
        return [{"name": "all", "params": [p for p in self.parameters() if p.requires_grad]}]
