#!/usr/bin/env bash
# The robust top-up of C2G-Synth's splits, frozen as tools/robust_topup.py printed it on 2026-12-18
# after each split was re-judged (the objects the robust bar left short of 20 grasps, grouped by how many they
# lack). Resumable: rerun this script (finished shards are skipped; per-object checkpoints under
# assets/data/grasps/.partial resume). Usage: tools/run_robust_topup.sh [test|val|all|test2|test3|val2|train1|train2|train3]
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
# Train, third group (2026-12-23, session 9, every train shard re-judged, after the first pass of train2): the
# 47 objects with 5-9 grasps at the bar, for the bar of 10 grasps on 500 objects (`tools/robust_topup.py --split
# train --target 10 --min-current 5 --seed 6`); then the 169 objects with the highest robust yield (20-30 grasps at
# the bar), each asked for the grasps it lacks of 31, for the bar of 10,000 grasps (`--target 31 --min-current 20
# --seed 8`): the grasps are cheapest where most synthesised grasps hold. The bars do not need train2's second pass.
if [ "$WHICH" = train3 ]; then
$PY -m c2g_core.scripts.main data synth default --split train --out "$OUT" --shard all/1 --seed 6 --grasps-per-object 5 --max-rounds 12 --iterations 400 --filter.robust-runs 8 --filter.min-hold-rate 0.75 --object-ids pb_blob_170 pb_blob_171 pb_blob_397 pb_blob_794 proc_banana_04286 proc_banana_08667 proc_banana_10281 proc_banana_47154 proc_banana_82274 proc_banana_82383 proc_banana_95094 proc_bottle_30775 proc_bowl_57152 proc_bowl_67272 proc_box_78107 proc_camera_09074 proc_camera_67195 proc_camera_89886 proc_cellphone_09513 proc_cellphone_51267 proc_flashlight_17357 proc_flashlight_34074 proc_flashlight_35050 proc_flashlight_44540 proc_flashlight_52164 proc_flashlight_53205 proc_flashlight_74943 proc_flashlight_81310 proc_flashlight_81416 proc_flashlight_99576 proc_fruit_86371 proc_hammer_56282 proc_hammer_73460 proc_remote_07031 proc_remote_07354 proc_remote_15948 proc_remote_32555 proc_remote_63396 proc_remote_67255 proc_remote_67366 proc_remote_70160 proc_remote_74440 proc_remote_92499 proc_wineglass_01169 proc_wineglass_24859 proc_wineglass_47186 proc_wineglass_58028
$PY -m c2g_core.scripts.main data synth default --split train --out "$OUT" --shard all/1 --seed 8 --grasps-per-object 5 --max-rounds 12 --iterations 400 --filter.robust-runs 8 --filter.min-hold-rate 0.75 --object-ids pb_blob_044 pb_blob_150 pb_blob_283 pb_blob_341 pb_blob_420 pb_blob_588 pb_blob_652 pb_blob_717 pb_blob_764 pb_blob_905 pb_blob_984 proc_bowl_13507 proc_bowl_31020 proc_bowl_53132 proc_bowl_57881 proc_bowl_70386 proc_bowl_72138 proc_bowl_84012 proc_knife_30877 proc_knife_51061 proc_knife_63549 proc_knife_88002 proc_knife_92571 proc_knife_95839 proc_mug_31964 proc_mug_52524 proc_mug_57958 proc_mug_58979 proc_mug_88437 proc_mug_92045 proc_wineglass_62977
$PY -m c2g_core.scripts.main data synth default --split train --out "$OUT" --shard all/1 --seed 9 --grasps-per-object 10 --max-rounds 12 --iterations 400 --filter.robust-runs 8 --filter.min-hold-rate 0.75 --object-ids pb_blob_001 pb_blob_012 pb_blob_020 pb_blob_030 pb_blob_038 pb_blob_060 pb_blob_090 pb_blob_095 pb_blob_156 pb_blob_159 pb_blob_172 pb_blob_198 pb_blob_202 pb_blob_205 pb_blob_209 pb_blob_212 pb_blob_213 pb_blob_214 pb_blob_264 pb_blob_273 pb_blob_285 pb_blob_289 pb_blob_368 pb_blob_370 pb_blob_382 pb_blob_436 pb_blob_487 pb_blob_491 pb_blob_517 pb_blob_519 pb_blob_526 pb_blob_528 pb_blob_533 pb_blob_537 pb_blob_544 pb_blob_564 pb_blob_600 pb_blob_635 pb_blob_642 pb_blob_645 pb_blob_693 pb_blob_702 pb_blob_731 pb_blob_732 pb_blob_734 pb_blob_739 pb_blob_769 pb_blob_783 pb_blob_797 pb_blob_809 pb_blob_862 pb_blob_872 pb_blob_892 pb_blob_951 pb_blob_952 pb_blob_953 pb_blob_965 pb_blob_968 pb_bunny pb_torus proc_banana_71012 proc_banana_82192 proc_bowl_07294 proc_bowl_37942 proc_bowl_68537 proc_bowl_84536 proc_bowl_98057 proc_flashlight_78839 proc_hammer_22587 proc_hammer_23888 proc_hammer_45208 proc_hammer_63140 proc_hammer_87838 proc_knife_00803 proc_knife_16436 proc_knife_18269 proc_knife_26977 proc_knife_27199 proc_knife_31590 proc_knife_34424 proc_knife_50984 proc_knife_52687 proc_knife_57410 proc_knife_63846 proc_knife_66786 proc_knife_73646 proc_knife_81228 proc_knife_86293 proc_knife_98345 proc_knife_99477 proc_mug_00640 proc_mug_03582 proc_mug_18749 proc_mug_36188 proc_mug_44702 proc_mug_52329 proc_mug_52900 proc_mug_54346 proc_mug_57767 proc_mug_65934 proc_mug_74140 proc_mug_77251 proc_mug_96569 proc_mug_97811 proc_mug_98171 proc_wineglass_13465 proc_wineglass_19925 proc_wineglass_28570 proc_wineglass_55770 proc_wineglass_88327
$PY -m c2g_core.scripts.main data synth default --split train --out "$OUT" --shard all/1 --seed 10 --grasps-per-object 15 --max-rounds 12 --iterations 400 --filter.robust-runs 8 --filter.min-hold-rate 0.75 --object-ids pb_blob_034 pb_blob_118 pb_blob_191 pb_blob_215 pb_blob_242 pb_blob_379 pb_blob_421 pb_blob_450 pb_blob_475 pb_blob_486 pb_blob_555 pb_blob_589 pb_blob_601 pb_blob_615 pb_blob_624 pb_blob_684 pb_blob_825 pb_blob_829 pb_blob_831 pb_blob_841 pb_blob_848 pb_blob_920 pb_blob_977 proc_bowl_38884 proc_cellphone_26789 proc_flashlight_39163 proc_knife_88113 proc_wineglass_71673
fi
