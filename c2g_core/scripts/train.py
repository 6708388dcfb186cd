"""``c2g train contact|grasp|param2mesh <preset>``: train one of the networks.

Examples::

    c2g train contact smoke --out /tmp/run                 # two steps on built-in synthetic data
    c2g train contact cpu --data DATA --out runs/contact
    c2g train grasp cpu --data DATA --contact-checkpoint runs/contact/model.safetensors
    c2g train contact cpu --data DATA --out runs/contact --resume
    torchrun --nproc-per-node 2 -m c2g_core.scripts.train contact paper --data DATA   # DDP
"""

from __future__ import annotations

import dataclasses
import logging
from typing import TYPE_CHECKING, Annotated, Union

import tyro

from c2g_core.train.config import ContactTrainConfig, GraspTrainConfig, Param2MeshTrainConfig
from c2g_core.train.presets import CONTACT_PRESETS, GRASP_PRESETS, PARAM2MESH_PRESETS


def _preset_type(presets: dict):
    return tyro.extras.subcommand_type_from_defaults(
        defaults={k: c for k, (_, c) in presets.items()}, descriptions={k: d for k, (d, _) in presets.items()}
    )


if TYPE_CHECKING:
    ContactPreset = ContactTrainConfig
    GraspPreset = GraspTrainConfig
    Param2MeshPreset = Param2MeshTrainConfig
else:
    ContactPreset = _preset_type(CONTACT_PRESETS)
    GraspPreset = _preset_type(GRASP_PRESETS)
    Param2MeshPreset = _preset_type(PARAM2MESH_PRESETS)


@dataclasses.dataclass(frozen=True)
class ContactCommand:
    """Train the ContactCVAE (stage 1: object → contact maps)."""

    run: Annotated[ContactPreset, tyro.conf.arg(name="")]


@dataclasses.dataclass(frozen=True)
class GraspCommand:
    """Train GraspNet (stage 2: object + contact map → hand), on GT and reconstructed maps."""

    run: Annotated[GraspPreset, tyro.conf.arg(name="")]


@dataclasses.dataclass(frozen=True)
class Param2MeshCommand:
    """Train the Param2Mesh baseline (a CVAE over hand parameters)."""

    run: Annotated[Param2MeshPreset, tyro.conf.arg(name="")]


TrainCommand = Union[
    Annotated[ContactCommand, tyro.conf.subcommand("contact")],
    Annotated[GraspCommand, tyro.conf.subcommand("grasp")],
    Annotated[Param2MeshCommand, tyro.conf.subcommand("param2mesh")],
]


def main(cfg: Annotated[TrainCommand, tyro.conf.arg(name="")]) -> None:
    """Train ContactCVAE, GraspNet or the Param2Mesh baseline (presets: paper, cpu, smoke)."""
    from c2g_core.train.run import train

    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    result = train(cfg.run)
    logging.getLogger(__name__).info(
        "done: %d steps (%d skipped); checkpoint %s; model %s",
        result.step, result.skipped_steps, result.checkpoint, result.model_path,
    )  # fmt: skip


def entrypoint() -> None:
    """Run ``train`` as its own command (``python -m c2g_core.scripts.train``)."""
    tyro.cli(main)


if __name__ == "__main__":
    entrypoint()
