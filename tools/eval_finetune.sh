#!/usr/bin/env bash
# Measure fine-tuned networks against the shipped ones, everything else shipped: the networks' own figures on val
# (tools/measure_models.py: reconstruction Dice, prior coverage, GraspNet's vertex error with GT maps) and the val
# pipeline (`c2g eval --rows pap`), to pair by object with the shipped weights' run (tools/compare_rows.py).
#   tools/eval_finetune.sh contact|grasp RUN_DIR...
# Each RUN_DIR holds the model.safetensors of a `c2g train contact|grasp ... --init-weights` run. Outputs under
# docs/results/finetune/<run name>/ (models.json, val/, the run's logs), the shipped reference under
# .../shipped-<hash of the shipped weight files>/ (made on first use, so new shipped weights get a new reference;
# .../shipped/ is the GraspNet shipped until 2026-12-24). Rerun a reference made by older code (REF=DIR overrides).
# CONTACT=DIR (a folder with contact_cvae.safetensors and .yaml) replaces the shipped ContactCVAE too, for a GraspNet
# trained on that ContactCVAE's reconstructions:  CONTACT=docs/results/finetune/contact-ft-kl10 tools/eval_finetune.sh grasp RUN
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PY:-.venv/bin/python}
OUT=${OUT:-docs/results/finetune}
SHIPPED=assets/checkpoints
NET=$1; shift
case "$NET" in contact) FILE=contact_cvae ;; grasp) FILE=graspnet ;; *) echo "first argument: contact or grasp" >&2; exit 2 ;; esac
REF=${REF:-$OUT/shipped-$(cat "$SHIPPED"/*.safetensors | sha256sum | cut -c1-8)}
mkdir -p "$REF"
[ -f "$REF/models.json" ] || $PY tools/measure_models.py --split val --max-grasps 1000 --out "$REF/models.json"
[ -f "$REF/val/results.json" ] || .venv/bin/c2g eval --objects val --grasps-per-object 8 --rows pap --workers 2 --out "$REF/val"
for run in "$@"; do
  name=$(basename "$run")
  ck=$(mktemp -d)
  for f in contact_cvae graspnet param2mesh; do
    ln -s "$PWD/$SHIPPED/$f.safetensors" "$ck/$f.safetensors"
    [ -f "$SHIPPED/$f.yaml" ] && ln -s "$PWD/$SHIPPED/$f.yaml" "$ck/$f.yaml"
  done
  rm -f "$ck/$FILE.safetensors" "$ck/$FILE.yaml"
  if [ -n "${CONTACT:-}" ]; then
    rm -f "$ck/contact_cvae.safetensors" "$ck/contact_cvae.yaml"
    cp "$CONTACT/contact_cvae.safetensors" "$CONTACT/contact_cvae.yaml" "$ck/"
  fi
  cp "$run/model.safetensors" "$ck/$FILE.safetensors"
  [ -f "$run/model.yaml" ] && cp "$run/model.yaml" "$ck/$FILE.yaml"
  mkdir -p "$OUT/$name"
  [ -f "$OUT/$name/models.json" ] || $PY tools/measure_models.py --split val --max-grasps 1000 --checkpoint "$ck" --out "$OUT/$name/models.json"
  # the same figures on train grasps: how well the networks fit what they were trained on
  [ -f "$OUT/$name/models_train.json" ] || $PY tools/measure_models.py --split train --max-grasps 1000 --checkpoint "$ck" --out "$OUT/$name/models_train.json"
  [ -f "$OUT/$name/val/results.json" ] || .venv/bin/c2g eval --objects val --grasps-per-object 8 --rows pap --workers 2 --checkpoint "$ck" --out "$OUT/$name/val"
  cp "$run/train_log.csv" "$run/val_log.csv" "$run/config.yaml" "$OUT/$name/" 2>/dev/null || true
  gzip -f "$OUT/$name/train_log.csv" 2>/dev/null || true
  for m in expected_success success vol_cm3; do
    $PY tools/compare_rows.py "$REF/val/results.json" --against "$OUT/$name/val/results.json" --a pap --metric $m
  done | tee "$OUT/$name/paired_against_shipped.txt"
  rm -rf "$ck"
done
