#!/usr/bin/env bash
# C2G-Synth production run. Resumable: rerun this script (finished shards/objects are skipped).
# Every line is one pass over a split's objects; a pass with --seed s > 0 writes shard_<i>_of_<n>_seed<s>.npz next
# to the seed-0 shards, and the dataset reads them all (docs/dataset_card.md, "Passes").
set -euo pipefail
cd "$(dirname "$0")/.."
PY=.venv/bin/python
SYNTH="$PY -m c2g_core.scripts.data synth default --out assets/data/grasps"

# Pass 1 (seed 0): test and val first (their GT grasps are what the model card and `c2g eval` measure against).
$SYNTH --split test  --shard all/4  --grasps-per-object 20 --max-rounds 6
$SYNTH --split val   --shard all/3  --grasps-per-object 20 --max-rounds 6

# Top-up (seed 1) of the val/test objects that pass 1 left short of 20 grasps but with ≥ 10 in its 192 candidates,
# i.e. the ones another 192 candidates can bring to 20 (the list is frozen: it was read off the pass-1 shards).
$SYNTH --split val  --shard all/1 --seed 1 --grasps-per-object 10 --max-rounds 6 \
  --object-ids proc_bottle_67084 proc_bowl_37537 proc_cellphone_01598 proc_wineglass_02400
$SYNTH --split test --shard all/1 --seed 1 --grasps-per-object 10 --max-rounds 6 \
  --object-ids proc_bottle_93499 proc_bowl_87499 proc_camera_85982 proc_cellphone_34428 \
  proc_wineglass_66695 proc_wineglass_41794 pb_duck

# Train: pass 1 (seed 0) gives ~8 grasps per object, pass 2 (seed 1) up to 20 more; 13,430 in all, 537 of the 660
# objects with >= 10 (c2g data stats, dataset card "Counts").
# Train shards 0-9 of pass 1 were made at the default 800 optimisation steps; a paired sweep then showed that 400
# steps pass 1.5x more candidates per CPU second with the same filter (dataset card, "Optimisation length"), so the
# rest of train runs at 400. Each shard records its settings, so `c2g data verify` remakes either kind.
# Pass 1 covers the 530 objects of the base catalog; the 130 of the train extension (dataset card, "Train
# extension") were added after it and get their grasps from pass 2 on.
$SYNTH --split train --shard all/53 --grasps-per-object 10 --max-rounds 4 --iterations 400 --limit-objects 530
# From shard 4 of pass 2 on, the 99 base objects that pass 1 kept fewer than 3 grasps of (cans, jars, boxes, fruit:
# a pass rate under 2 %) are left out of pass 2: their 4 rounds each would add ~1 grasp apiece and none would reach
# 10, at 1.2 h of the 2 cores (tools/synth_projection.py --pass2-skip-below 3; the list is frozen in the file).
$SYNTH --split train --shard all/53 --seed 1 --grasps-per-object 20 --max-rounds 4 --iterations 400 \
  --skip-object-ids $(grep -v '^#' tools/synth_pass2_skip.txt)

# Second top-up (seed 2) of the val/test objects that the passes above left at 1-19 grasps with a pass rate of
# >= 3 % (up to 18 rounds, 576 hands: at that rate enough for 20 in all; the list is frozen, read off the shards on
# 2026-12-17). The others short of 20 pass under 2.5 % (dataset card, "Why boxes, jars, cans and fruit ...").
$SYNTH --split val  --shard all/1 --seed 2 --grasps-per-object 12 --max-rounds 18 --object-ids proc_flashlight_79602
$SYNTH --split test --shard all/1 --seed 2 --grasps-per-object 14 --max-rounds 18 \
  --object-ids proc_can_41456 proc_bottle_81580 proc_remote_12996 proc_camera_58027 proc_bottle_93499
