"""Copy a training-codes file with the posterior standard deviations scaled, to try the priors that draw from it.

    .venv/bin/python tools/scale_code_spread.py DIR/contact_latent_codes.safetensors --scale 0 --out OUT_DIR

With ``--scale 0`` the ``training-codes`` and ``neighbours`` priors draw posterior means μ_i instead of samples
μ_i + σ_i ε (docs/model_card.md, "The KL weight ×0.5, and a learned conditional prior, tried"). ``OUT_DIR`` gets
the scaled file under the same name; link the weights' other files beside it to evaluate with ``--checkpoint
OUT_DIR``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from safetensors import safe_open
from safetensors.torch import load_file, save_file


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("codes", type=Path, help="a contact_latent_codes.safetensors file")
    ap.add_argument("--scale", type=float, required=True, help="factor on every posterior standard deviation")
    ap.add_argument("--out", type=Path, required=True, help="output folder")
    args = ap.parse_args()
    tensors = load_file(str(args.codes))
    with safe_open(str(args.codes), "pt") as f:
        meta = dict(f.metadata() or {})
    tensors["std"] = tensors["std"] * args.scale
    meta["std_scale"] = str(args.scale)
    args.out.mkdir(parents=True, exist_ok=True)
    out = args.out / args.codes.name
    save_file(tensors, str(out), metadata=meta)
    print(f"wrote {out}: {len(tensors['std'])} codes, standard deviations ×{args.scale:g}")


if __name__ == "__main__":
    main()
