#!/usr/bin/env bash
# The shipped GraspNet (since 2026-12-24) as it was made: three fine-tunes of the GraspNet shipped before, each a
# fresh run (new optimiser and schedule) from the previous one's weights, then the export to assets/checkpoints.
#   bash tools/finetune_shipped_graspnet.sh              # ~2 h 40 min of step time on the 2-core CPU
#   INIT=PATH bash tools/finetune_shipped_graspnet.sh    # start from other GraspNet weights
#   SHIP=0 bash tools/finetune_shipped_graspnet.sh       # leave assets/checkpoints alone (compare first)
# 1. robust train grasps (>= 6 of 8 perturbed runs of both robust tests), lambda_cst 0.005, 3000 steps;
# 2. the same, continued 6000 steps on the split's robust grasp set (GraspNet's val error flattens at 2.2 cm);
# 3. 3000 steps with the hand-depth loss (weight 1) and the paper's lambda_cst 0.05.
# The runs of 2026-12-23/24 read the train split as it stood then (re-judging and top-ups were still adding
# grasps), so a rerun gives close, not identical, weights. Model card: "How they were made".
set -euo pipefail
cd "$(dirname "$0")/.."
C2G=${C2G:-.venv/bin/c2g}
INIT=${INIT:-docs/results/finetune/shipped/graspnet.safetensors}
CONTACT=${CONTACT:-assets/checkpoints/contact_cvae.safetensors}
COMMON=(--data assets/data/grasps --trainer.epochs 100000 --contact-checkpoint "$CONTACT" --trainer.threads 2
  --trainer.lr 0.0003 --trainer.warmup-steps 100)
$C2G train grasp cpu "${COMMON[@]}" --init-weights "$INIT" --trainer.max-steps 3000 --min-hold-rate 0.75 \
  --model.weights.consistency 0.005 --out runs/grasp-ft-robust
$C2G train grasp cpu "${COMMON[@]}" --init-weights runs/grasp-ft-robust/model.safetensors --trainer.max-steps 6000 \
  --model.weights.consistency 0.005 --out runs/grasp-ft-robust2
$C2G train grasp cpu "${COMMON[@]}" --init-weights runs/grasp-ft-robust2/model.safetensors --trainer.max-steps 3000 \
  --model.weights.consistency 0.05 --model.weights.hand-depth 1.0 --out runs/grasp-ft-depth1-cst05
if [[ "${SHIP:-1}" == 1 ]]; then
  .venv/bin/python tools/ship_weights.py --grasp runs/grasp-ft-depth1-cst05/model.safetensors
fi
