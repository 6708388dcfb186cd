#!/usr/bin/env bash
# The robust top-up of C2G-Synth's splits, frozen as tools/robust_topup.py printed it on 2026-12-18
# after each split was re-judged (the objects the robust bar left short of 20 grasps, grouped by how many they
# lack). Resumable: rerun this script (finished shards are skipped; per-object checkpoints under
# assets/data/grasps/.partial resume). Usage: tools/run_robust_topup.sh [test|val|all|test2|test3|val2|train1|train2]
# (default all: test and val).
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PY:-.venv/bin/python}
OUT=${OUT:-assets/data/grasps}
WHICH=${1:-all}
if [ "$WHICH" = test ] || [ "$WHICH" = all ]; then
$PY -m c2g_core.scripts.main data synth default --split test --out "$OUT" --shard all/1 --seed 3 --grasps-per-object 5 --max-rounds 12 --iterations 400 --filter.robust-runs 8 --filter.min-hold-rate 0.75 --object-ids pb_blob_768 pb_mug proc_bowl_71876 proc_bowl_87499 proc_knife_27095 proc_mug_08891 proc_mug_60223
$PY -m c2g_core.scripts.main data synth default --split test --out "$OUT" --shard all/1 --seed 4 --grasps-per-object 10 --max-rounds 12 --iterations 400 --filter.robust-runs 8 --filter.min-hold-rate 0.75 --object-ids pb_blob_147 pb_blob_183 pb_blob_204 pb_blob_638 pb_blob_907 pb_blob_961 pb_duck proc_banana_55480 proc_banana_86033 proc_camera_58027 proc_camera_85982 proc_cellphone_31015 proc_cellphone_34428 proc_flashlight_11684 proc_hammer_97548 proc_knife_56638
$PY -m c2g_core.scripts.main data synth default --split test --out "$OUT" --shard all/1 --seed 5 --grasps-per-object 15 --max-rounds 12 --iterations 400 --filter.robust-runs 8 --filter.min-hold-rate 0.75 --object-ids pb_blob_399 proc_bottle_81580 proc_bottle_93499 proc_can_41456 proc_flashlight_75299 proc_hammer_90235 proc_remote_27697
$PY -m c2g_core.scripts.main data synth default --split test --out "$OUT" --shard all/1 --seed 6 --grasps-per-object 20 --max-rounds 12 --iterations 400 --filter.robust-runs 8 --filter.min-hold-rate 0.75 --object-ids proc_remote_12996
fi
if [ "$WHICH" = val ] || [ "$WHICH" = all ]; then
$PY -m c2g_core.scripts.main data synth default --split val --out "$OUT" --shard all/1 --seed 3 --grasps-per-object 5 --max-rounds 12 --iterations 400 --filter.robust-runs 8 --filter.min-hold-rate 0.75 --object-ids pb_blob_004 pb_blob_050 pb_blob_053 pb_blob_265 pb_blob_390 pb_blob_400 pb_blob_535 pb_blob_868 pb_blob_935 proc_cellphone_01598 proc_hammer_82161 proc_knife_06393 proc_mug_30648
$PY -m c2g_core.scripts.main data synth default --split val --out "$OUT" --shard all/1 --seed 4 --grasps-per-object 10 --max-rounds 12 --iterations 400 --filter.robust-runs 8 --filter.min-hold-rate 0.75 --object-ids pb_blob_135 pb_blob_206 pb_blob_562 pb_blob_653 pb_blob_896 proc_bottle_67084 proc_flashlight_79602 proc_remote_91508
$PY -m c2g_core.scripts.main data synth default --split val --out "$OUT" --shard all/1 --seed 5 --grasps-per-object 15 --max-rounds 12 --iterations 400 --filter.robust-runs 8 --filter.min-hold-rate 0.75 --object-ids pb_blob_654 proc_banana_74819
$PY -m c2g_core.scripts.main data synth default --split val --out "$OUT" --shard all/1 --seed 6 --grasps-per-object 20 --max-rounds 12 --iterations 400 --filter.robust-runs 8 --filter.min-hold-rate 0.75 --object-ids proc_can_82735
fi
# Second round for test (2026-12-18, after the first: 29 of 40 objects at 20; these 4 are the ones within reach,
# the bottles and the can with 24 rounds): tools/run_robust_topup.sh test2
if [ "$WHICH" = test2 ]; then
$PY -m c2g_core.scripts.main data synth default --split test --out "$OUT" --shard all/1 --seed 7 --grasps-per-object 5 --max-rounds 12 --iterations 400 --filter.robust-runs 8 --filter.min-hold-rate 0.75 --object-ids proc_remote_12996
$PY -m c2g_core.scripts.main data synth default --split test --out "$OUT" --shard all/1 --seed 8 --grasps-per-object 10 --max-rounds 24 --iterations 400 --filter.robust-runs 8 --filter.min-hold-rate 0.75 --object-ids proc_bottle_93499 proc_can_41456
$PY -m c2g_core.scripts.main data synth default --split test --out "$OUT" --shard all/1 --seed 9 --grasps-per-object 15 --max-rounds 24 --iterations 400 --filter.robust-runs 8 --filter.min-hold-rate 0.75 --object-ids proc_bottle_81580
fi
# Train, first group (2026-12-18, session 4): train shards 000-011 (both seeds) are re-judged; of their 148 objects
# these 10 have 8 or 9 grasps at the bar, 1-2 short of the 10 the train bar asks. The rest of train's top-up is
# planned once every train shard is re-judged (tools/robust_topup.py --split train).
if [ "$WHICH" = train1 ]; then
$PY -m c2g_core.scripts.main data synth default --split train --out "$OUT" --shard all/1 --seed 3 --grasps-per-object 2 --max-rounds 12 --iterations 400 --filter.robust-runs 8 --filter.min-hold-rate 0.75 --object-ids proc_bottle_72940 proc_camera_62310 proc_cellphone_96604 proc_fruit_57068 proc_bowl_51570 proc_bowl_96869 proc_bowl_00640 proc_bowl_67721 proc_cellphone_29436 proc_banana_39944
fi
# Third round for test (2026-12-18, after test2: 31 of 40 objects at 20; the can is the one within reach, 16 at the
# bar; the other eight have 0-2 grasps, the hard categories).
if [ "$WHICH" = test3 ]; then
$PY -m c2g_core.scripts.main data synth default --split test --out "$OUT" --shard all/1 --seed 10 --grasps-per-object 5 --max-rounds 24 --iterations 400 --filter.robust-runs 8 --filter.min-hold-rate 0.75 --object-ids proc_can_41456
fi
# Train, second group (2026-12-22, session 5): train shards 000-018 (both seeds) and 019 (seed 0) were re-judged;
# of the objects whose grasps all were, these 44 have 3-9 grasps at the bar (`tools/robust_topup.py --split train --target 10 --judged-only --seed 4`).
if [ "$WHICH" = train2 ]; then
$PY -m c2g_core.scripts.main data synth default --split train --out "$OUT" --shard all/1 --seed 4 --grasps-per-object 5 --max-rounds 12 --iterations 400 --filter.robust-runs 8 --filter.min-hold-rate 0.75 --object-ids pb_blob_098 proc_bottle_01652 proc_bottle_03358 proc_bottle_55986 proc_bottle_60655 proc_bottle_81312 proc_bowl_63124 proc_box_79918 proc_box_96229 proc_camera_19950 proc_camera_45023 proc_camera_56999 proc_camera_75821 proc_camera_76686 proc_camera_94209 proc_cellphone_18322 proc_cellphone_22620 proc_cellphone_56223 proc_cellphone_72984 proc_cellphone_75781 proc_cellphone_76910 proc_cellphone_89856 proc_cellphone_92718 proc_cellphone_96683 proc_cellphone_98289 proc_mug_21444 proc_mug_72001 proc_remote_03999 proc_remote_31799 proc_remote_35701 proc_remote_86869
$PY -m c2g_core.scripts.main data synth default --split train --out "$OUT" --shard all/1 --seed 5 --grasps-per-object 10 --max-rounds 12 --iterations 400 --filter.robust-runs 8 --filter.min-hold-rate 0.75 --object-ids pb_blob_014 proc_banana_05210 proc_banana_74903 proc_bottle_00273 proc_bottle_39413 proc_bottle_64930 proc_box_96931 proc_cellphone_04968 proc_cellphone_43824 proc_remote_21085 proc_remote_59367 proc_remote_78966 proc_remote_98525
fi
# Second round for val (2026-12-22, session 6): 24 of 30 val objects at 20; the flashlight is the one short that
# is not of a hard category (18 at the bar).
if [ "$WHICH" = val2 ]; then
$PY -m c2g_core.scripts.main data synth default --split val --out "$OUT" --shard all/1 --seed 7 --grasps-per-object 5 --max-rounds 12 --iterations 400 --filter.robust-runs 8 --filter.min-hold-rate 0.75 --object-ids proc_flashlight_79602
fi
