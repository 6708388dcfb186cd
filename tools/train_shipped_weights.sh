#!/usr/bin/env bash
# Retrain the three shipped networks on C2G-Synth and export them to assets/checkpoints (one command).
#   bash tools/train_shipped_weights.sh            # the cpu preset (what the shipped weights use)
#   PRESET=paper bash tools/train_shipped_weights.sh   # the paper's settings (for a GPU)
# Extra arguments are passed to every `c2g train` call, e.g. --trainer.max-steps 2000.
set -euo pipefail
cd "$(dirname "$0")/.."
PRESET=${PRESET:-cpu}
DATA=${DATA:-assets/data/grasps}
C2G=${C2G:-.venv/bin/c2g}
$C2G train contact "$PRESET" --data "$DATA" --out "runs/contact-$PRESET" "$@"
$C2G train grasp "$PRESET" --data "$DATA" --out "runs/grasp-$PRESET" \
  --contact-checkpoint "runs/contact-$PRESET/model.safetensors" "$@"
$C2G train param2mesh "$PRESET" --data "$DATA" --out "runs/param2mesh-$PRESET" "$@"
.venv/bin/python tools/ship_weights.py --contact "runs/contact-$PRESET/model.safetensors" \
  --grasp "runs/grasp-$PRESET/model.safetensors" --param2mesh "runs/param2mesh-$PRESET/model.safetensors"
