#!/usr/bin/env bash
# C2G-Synth production run. Resumable: rerun this script (finished shards/objects are skipped).
# Order: test and val first (their GT grasps are what the model card and `c2g eval` measure against; the first
# four train shards already exist), then the remaining train shards.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=.venv/bin/python
$PY -m c2g_core.scripts.data synth default --split test  --shard all/4  --grasps-per-object 20 --max-rounds 6
$PY -m c2g_core.scripts.data synth default --split val   --shard all/3  --grasps-per-object 20 --max-rounds 6
$PY -m c2g_core.scripts.data synth default --split train --shard all/53 --grasps-per-object 10 --max-rounds 4
