#!/usr/bin/env bash
# The robust top-up of C2G-Synth's test split, frozen as tools/robust_topup.py printed it on 2026-12-18 after test
# was re-judged (the objects the robust bar left short of 20 grasps, grouped by how many they lack). Resumable:
# rerun this script (finished shards are skipped; per-object checkpoints under assets/data/grasps/.partial resume).
# After it: `.venv/bin/python tools/robust_topup.py --split val --seed 3` prints the val top-up (freeze it here too).
set -euo pipefail
cd "$(dirname "$0")/.."
PY=.venv/bin/python
$PY -m c2g_core.scripts.main data synth default --split test --out assets/data/grasps --shard all/1 --seed 3 --grasps-per-object 5 --max-rounds 12 --iterations 400 --filter.robust-runs 8 --filter.min-hold-rate 0.75 --object-ids pb_blob_768 pb_mug proc_bowl_71876 proc_bowl_87499 proc_knife_27095 proc_mug_08891 proc_mug_60223
$PY -m c2g_core.scripts.main data synth default --split test --out assets/data/grasps --shard all/1 --seed 4 --grasps-per-object 10 --max-rounds 12 --iterations 400 --filter.robust-runs 8 --filter.min-hold-rate 0.75 --object-ids pb_blob_147 pb_blob_183 pb_blob_204 pb_blob_638 pb_blob_907 pb_blob_961 pb_duck proc_banana_55480 proc_banana_86033 proc_camera_58027 proc_camera_85982 proc_cellphone_31015 proc_cellphone_34428 proc_flashlight_11684 proc_hammer_97548 proc_knife_56638
$PY -m c2g_core.scripts.main data synth default --split test --out assets/data/grasps --shard all/1 --seed 5 --grasps-per-object 15 --max-rounds 12 --iterations 400 --filter.robust-runs 8 --filter.min-hold-rate 0.75 --object-ids pb_blob_399 proc_bottle_81580 proc_bottle_93499 proc_can_41456 proc_flashlight_75299 proc_hammer_90235 proc_remote_27697
$PY -m c2g_core.scripts.main data synth default --split test --out assets/data/grasps --shard all/1 --seed 6 --grasps-per-object 20 --max-rounds 12 --iterations 400 --filter.robust-runs 8 --filter.min-hold-rate 0.75 --object-ids proc_remote_12996
