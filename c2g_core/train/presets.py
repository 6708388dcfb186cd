"""Presets of ``c2g train``: ``paper`` (the paper's settings), ``cpu`` (fits a 2-core CPU), ``smoke`` (tests)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

from c2g_core.networks.contact_cvae import ContactCVAEConfig
from c2g_core.networks.graspnet import GraspLossWeights, GraspNetConfig
from c2g_core.networks.param2mesh import Param2MeshConfig
from c2g_core.networks.pointnet import PointNetEncoderConfig
from c2g_core.train.config import ContactTrainConfig, GraspTrainConfig, Param2MeshTrainConfig, TrainerConfig
from c2g_core.train.synthetic import SyntheticDataConfig

# ---------------------------------------------------------------------- encoders
_PAPER_ENC3 = PointNetEncoderConfig(in_channels=3, input_transform=True, feature_transform=True)
_PAPER_ENC4 = dataclasses.replace(_PAPER_ENC3, in_channels=4)
_CPU_ENC3 = PointNetEncoderConfig(
    in_channels=3, widths=(64, 128, 128, 256, 512), input_transform=False, feature_transform=False
)
_CPU_ENC4 = dataclasses.replace(_CPU_ENC3, in_channels=4)
_SMOKE_ENC3 = PointNetEncoderConfig(
    in_channels=3, widths=(8, 16, 32), input_transform=True, feature_transform=True,
    tnet_widths=(8, 16), tnet_fc_widths=(16,),
)  # fmt: skip
_SMOKE_ENC4 = dataclasses.replace(_SMOKE_ENC3, in_channels=4)

# ---------------------------------------------------------------------- trainers
PAPER_TRAINER = TrainerConfig(batch_size=32, lr=1e-4, epochs=130, num_points=2048)
# A CPU budget is a few thousand steps, where the paper's constant 1e-4 barely starts: a 10x peak rate with a
# warm-up and cosine decay gets much further in the same steps.
CPU_TRAINER = TrainerConfig(batch_size=32, lr=1e-3, lr_schedule="cosine", warmup_steps=200, epochs=30, num_points=1024,
                            amp="auto", threads=None, val_every=500, checkpoint_every=500)  # fmt: skip
SMOKE_TRAINER = TrainerConfig(
    batch_size=4, epochs=1, max_steps=2, num_points=128, val_every=1, val_max_batches=1, checkpoint_every=1,
    progress=False,
)  # fmt: skip
SMOKE_DATA = SyntheticDataConfig(num_train=8, num_val=4, num_points=256, objects=("mug", "duck"))

# ---------------------------------------------------------------------- networks
CONTACT_MODELS = {
    "paper": ContactCVAEConfig(condition_encoder=_PAPER_ENC3, posterior_encoder=_PAPER_ENC4),
    "cpu": ContactCVAEConfig(condition_encoder=_CPU_ENC3, posterior_encoder=_CPU_ENC4, decoder_widths=(256, 128, 64)),
    "smoke": ContactCVAEConfig(latent_dim=8, condition_encoder=_SMOKE_ENC3, posterior_encoder=_SMOKE_ENC4,
                               decoder_widths=(16, 8)),  # fmt: skip
}
GRASP_MODELS = {
    "paper": GraspNetConfig(encoder=_PAPER_ENC4),
    # In the contact frame: equivariant by construction, which a CPU budget cannot learn from augmentation. The
    # joint-limit term keeps the fingers anatomical; without it the penalty rose to 7 rad² (docs/model_card.md).
    # λ_cst is a tenth of the paper's: the summed consistency term at 0.05 dominates the gradient and GraspNet
    # cannot fit its data (model card, "Why GraspNet underfits"; val vertex error 2.55 against 3.37 cm).
    "cpu": GraspNetConfig(encoder=_CPU_ENC4, hidden_widths=(512, 256, 256, 128), frame="contact",
                          weights=GraspLossWeights(joint_limit=0.05, consistency=0.005)),  # fmt: skip
    "smoke": GraspNetConfig(encoder=_SMOKE_ENC4, hidden_widths=(32, 32, 16, 16)),
}
PARAM2MESH_MODELS = {
    "paper": Param2MeshConfig(object_encoder=_PAPER_ENC3),
    "cpu": Param2MeshConfig(object_encoder=_CPU_ENC3, hidden=256),
    "smoke": Param2MeshConfig(latent_dim=8, object_encoder=_SMOKE_ENC3, hidden=16),
}
_TRAINERS = {"paper": PAPER_TRAINER, "cpu": CPU_TRAINER, "smoke": SMOKE_TRAINER}
_DESCRIPTIONS = {
    "paper": "The paper's settings: N = 2048, full PointNet with input and feature T-Nets, 130 epochs (for a GPU).",
    "cpu": "What fits a 2-core CPU: no T-Nets, N = 1024, 512-d global feature, 30 epochs, Adam 1e-3 with warm-up "
           "and cosine decay; bf16 autocast only where the hardware runs bf16 natively, float32 elsewhere.",
    "smoke": "Two steps of tiny networks on built-in synthetic data (tests and CI).",
}


def _run_fields(name: str, task: str) -> dict:
    fields: dict = {"trainer": _TRAINERS[name], "out": Path(f"runs/{task}-{name}")}
    if name == "smoke":
        fields["synthetic"] = SMOKE_DATA
    return fields


CONTACT_PRESETS: dict[str, tuple[str, ContactTrainConfig]] = {
    n: (_DESCRIPTIONS[n], ContactTrainConfig(model=CONTACT_MODELS[n], **_run_fields(n, "contact"))) for n in _TRAINERS
}
GRASP_PRESETS: dict[str, tuple[str, GraspTrainConfig]] = {
    n: (_DESCRIPTIONS[n], GraspTrainConfig(model=GRASP_MODELS[n], **_run_fields(n, "grasp"))) for n in _TRAINERS
}
PARAM2MESH_PRESETS: dict[str, tuple[str, Param2MeshTrainConfig]] = {
    n: (_DESCRIPTIONS[n], Param2MeshTrainConfig(model=PARAM2MESH_MODELS[n], **_run_fields(n, "param2mesh")))
    for n in _TRAINERS
}
