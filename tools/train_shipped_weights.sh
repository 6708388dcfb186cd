#!/usr/bin/env bash
# Retrain the three shipped networks on C2G-Synth and export them to assets/checkpoints (one command).
#   bash tools/train_shipped_weights.sh                # the cpu preset (what the shipped weights use)
#   PRESET=paper bash tools/train_shipped_weights.sh   # the paper's settings (for a GPU)
# Step budgets are those of the shipped weights (CONTACT_STEPS, GRASP_STEPS, P2M_STEPS override them); extra
# arguments are passed to every `c2g train` call, e.g. --trainer.threads 2; CONTACT_ARGS, GRASP_ARGS and P2M_ARGS
# go to one stage only, e.g. CONTACT_ARGS="--trainer.kl-factor-end 10 --trainer.kl-ramp 0.5 1" (model card).
# On the robust grasp set (re-judged grasps that hold in at least 75 % of both robust tests):
#   bash tools/train_shipped_weights.sh --min-hold-rate 0.75
# Time-boxed stages: GRASP_ARGS="--trainer.max-minutes 90" stops GraspNet after 90 minutes (as at its step budget).
# Interrupted? Rerun with RESUME=1.
set -euo pipefail
cd "$(dirname "$0")/.."
PRESET=${PRESET:-cpu}
DATA=${DATA:-assets/data/grasps}
C2G=${C2G:-.venv/bin/c2g}
CONTACT_STEPS=${CONTACT_STEPS:-7500}
GRASP_STEPS=${GRASP_STEPS:-6500}
P2M_STEPS=${P2M_STEPS:-3000}
RESUME_FLAG=$([[ "${RESUME:-0}" == 1 ]] && echo --resume || echo --no-resume)
read -r -a CONTACT_EXTRA <<< "${CONTACT_ARGS:-}"
read -r -a GRASP_EXTRA <<< "${GRASP_ARGS:-}"
read -r -a P2M_EXTRA <<< "${P2M_ARGS:-}"
COMMON=(--data "$DATA" --trainer.epochs 100000 "$RESUME_FLAG")
$C2G train contact "$PRESET" "${COMMON[@]}" --out "runs/contact-$PRESET" --trainer.max-steps "$CONTACT_STEPS" \
  "${CONTACT_EXTRA[@]}" "$@"
$C2G train grasp "$PRESET" "${COMMON[@]}" --out "runs/grasp-$PRESET" --trainer.max-steps "$GRASP_STEPS" \
  --contact-checkpoint "runs/contact-$PRESET/model.safetensors" "${GRASP_EXTRA[@]}" "$@"
$C2G train param2mesh "$PRESET" "${COMMON[@]}" --out "runs/param2mesh-$PRESET" --trainer.max-steps "$P2M_STEPS" \
  "${P2M_EXTRA[@]}" "$@"
.venv/bin/python tools/ship_weights.py --contact "runs/contact-$PRESET/model.safetensors" \
  --grasp "runs/grasp-$PRESET/model.safetensors" --param2mesh "runs/param2mesh-$PRESET/model.safetensors"
