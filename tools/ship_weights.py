"""Export trained runs as the shipped weights in ``assets/checkpoints`` (fp16 where that loses nothing measurable).

    .venv/bin/python tools/ship_weights.py --contact runs/contact-cpu/model.safetensors \
        --grasp runs/grasp-cpu/model.safetensors [--param2mesh runs/param2mesh-cpu/model.safetensors]

Each network is optional: the ones not given keep their shipped file and their ``export.json`` entry.

For each network the tool saves an fp16 copy, reloads it, and compares its outputs with the fp32 model on a fixed
batch of bundled objects; if the largest difference exceeds the tolerance the fp32 weights are shipped instead.
The comparison is written to ``assets/checkpoints/export.json``.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import torch
import tyro

from c2g_core.checkpoint import load_checkpoint, load_model, save_checkpoint
from c2g_core.geometry import load_object
from c2g_core.hand import default_hand
from c2g_core.pipeline import CHECKPOINT_FILES


@dataclasses.dataclass(frozen=True)
class Args:
    contact: Path | None = None
    """Trained ContactCVAE (``model.safetensors`` of a ``c2g train contact`` run); not given: keep the shipped one."""
    grasp: Path | None = None
    """Trained GraspNet; not given: keep the shipped one."""
    param2mesh: Path | None = None
    """Trained Param2Mesh baseline (optional)."""
    out: Path = Path("assets/checkpoints")
    """Folder of the shipped weights."""
    contact_tol: float = 2e-3
    """Largest tolerated |Δ contact probability| of the fp16 copy."""
    vertex_tol_m: float = 2e-4
    """Largest tolerated |Δ vertex| (metres) of the fp16 copy."""


def _probe(model: torch.nn.Module, kind: str) -> np.ndarray:
    torch.manual_seed(0)
    pts = torch.stack([torch.as_tensor(np.array(load_object(n, num_points=1024).points)) for n in ("mug", "duck")])
    with torch.no_grad():
        if kind == "contact":
            return model.decode(pts, torch.randn(2, model.latent_dim)).numpy()
        if kind == "grasp":
            contact = torch.rand(2, pts.shape[1])
            return model(pts, contact).vertices.numpy()
        return model.sample(pts, 2, generator=torch.Generator().manual_seed(0)).vertices.numpy()


def main(args: Args) -> None:
    args.out.mkdir(parents=True, exist_ok=True)
    hand = default_hand()
    report_path = args.out / "export.json"
    # Networks not given keep their shipped file and their entry.
    report = json.loads(report_path.read_text()) if report_path.is_file() else {}
    for kind, src in (("contact", args.contact), ("grasp", args.grasp), ("param2mesh", args.param2mesh)):
        if src is None:
            continue
        model = load_model(src, hand=hand)
        ckpt = load_checkpoint(src)
        dst = args.out / CHECKPOINT_FILES[kind]
        ref = _probe(model, kind)
        save_checkpoint(dst, model, ckpt.config, dtype=torch.float16, metadata={"source": str(src)})
        half = _probe(load_model(dst, hand=hand), kind)
        err = float(np.abs(half - ref).max())
        tol = args.contact_tol if kind == "contact" else args.vertex_tol_m
        dtype = "float16"
        if err > tol:
            save_checkpoint(dst, model, ckpt.config, metadata={"source": str(src)})
            dtype = "float32"
        report[kind] = {"file": dst.name, "dtype": dtype, "fp16_max_abs_diff": err, "tolerance": tol,
                        "bytes": dst.stat().st_size, "step": ckpt.step}  # fmt: skip
    report_path.write_text(json.dumps(report, indent=2))
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main(tyro.cli(Args))
