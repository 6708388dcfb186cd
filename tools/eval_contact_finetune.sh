#!/usr/bin/env bash
# Measure fine-tuned ContactCVAEs against the shipped one: prior coverage and reconstruction (tools/measure_models.py)
# and the val pipeline with the shipped GraspNet (`c2g eval --rows pap`), paired by object with the shipped weights'
# run (tools/compare_rows.py). Usage: tools/eval_contact_finetune.sh RUN_DIR... (each holding model.safetensors of a
# `c2g train contact ... --init-weights assets/checkpoints/contact_cvae.safetensors` run). Outputs under
# docs/results/contact_kl_finetune/<run name>/.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PY:-.venv/bin/python}
OUT=${OUT:-docs/results/contact_kl_finetune}
SHIPPED=assets/checkpoints
mkdir -p "$OUT"
[ -f "$OUT/shipped/models.json" ] || { mkdir -p "$OUT/shipped"; $PY tools/measure_models.py --split val --max-grasps 1000 --out "$OUT/shipped/models.json"; }
[ -f "$OUT/shipped/val/results.json" ] || .venv/bin/c2g eval --objects val --grasps-per-object 8 --rows pap --workers 2 --out "$OUT/shipped/val"
for run in "$@"; do
  name=$(basename "$run")
  ck=$(mktemp -d)
  cp "$run/model.safetensors" "$ck/contact_cvae.safetensors"
  [ -f "$run/model.yaml" ] && cp "$run/model.yaml" "$ck/contact_cvae.yaml"
  for f in graspnet param2mesh; do ln -s "$PWD/$SHIPPED/$f.safetensors" "$ck/$f.safetensors"; [ -f "$SHIPPED/$f.yaml" ] && ln -s "$PWD/$SHIPPED/$f.yaml" "$ck/$f.yaml"; done
  mkdir -p "$OUT/$name"
  $PY tools/measure_models.py --split val --max-grasps 1000 --checkpoint "$ck" --out "$OUT/$name/models.json"
  [ -f "$OUT/$name/val/results.json" ] || .venv/bin/c2g eval --objects val --grasps-per-object 8 --rows pap --workers 2 --checkpoint "$ck" --out "$OUT/$name/val"
  cp "$run/train_log.csv" "$run/val_log.csv" "$run/config.yaml" "$OUT/$name/" 2>/dev/null || true
  rm -rf "$ck"
done
