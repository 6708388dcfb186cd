#!/usr/bin/env bash
# Download, here, the wheels an accelerator machine lacks for `tools/device/train.sh` into .whl/ (git-ignored).
# That machine has Python 3.12 with a CUDA torch, numpy, scipy, safetensors, jaxtyping, pyyaml, tqdm, matplotlib,
# networkx, scikit-learn and pillow, but no package index; c2g's other dependencies travel as these wheels (the
# versions pinned in pyproject.toml). The working tree that travels has a size limit (64 MiB with the wheels), so
# the script prints the total.
set -euo pipefail
cd "$(dirname "$0")/../.."
PIP=${PIP:-.venv/bin/pip}
rm -rf .whl && mkdir -p .whl
$PIP download -q --no-deps --only-binary=:all: --python-version 3.12 --implementation cp \
  --platform manylinux_2_28_x86_64 --platform manylinux_2_27_x86_64 --platform manylinux_2_24_x86_64 \
  --platform manylinux_2_17_x86_64 --platform manylinux2014_x86_64 --platform manylinux1_x86_64 -d .whl \
  trimesh==5.2.5 manifold3d==3.5.5 point-cloud-utils==0.34.0 rtree==1.4.1 tyro==1.0.17 \
  docstring-parser==0.18.0 typeguard==4.7.0
ls -la .whl
tracked=$(git ls-files -z | xargs -0 du -cb | tail -1 | cut -f1)
wheels=$(du -cb .whl/*.whl | tail -1 | cut -f1)
echo "tracked files $((tracked / 1048576)) MiB + wheels $((wheels / 1048576)) MiB (limit 64 MiB)"
