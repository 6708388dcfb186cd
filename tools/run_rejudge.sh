#!/usr/bin/env bash
# Re-judge every stored C2G-Synth grasp with the robust simulation test (test, then val, then train), in place.
# Resumable: rerun this script (re-judged shards are skipped, finished objects of a shard are checkpointed under
# assets/data/grasps/.partial/rejudge). Commits each split's shards as they finish when COMMIT=1.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=.venv/bin/python
for split in test val train; do
  for shard in $(ls assets/data/grasps/$split/shard_*.npz); do
    nice -n 10 $PY -m c2g_core.scripts.data rejudge --shards "$shard" --workers "${WORKERS:-2}"
    if [ "${COMMIT:-0}" = "1" ] && ! git diff --quiet -- "$shard"; then
      git add "$shard" && git commit -q -m "C2G-Synth: $shard re-judged with the robust simulation test" -- "$shard"
    fi
  done
done
