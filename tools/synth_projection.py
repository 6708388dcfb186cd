"""Project C2G-Synth's train counts once the passes of tools/run_c2g_synth.sh have run, from the rates measured so far.

    .venv/bin/python tools/synth_projection.py
    .venv/bin/python tools/synth_projection.py --json /tmp/projection.json

Each object's pass rate p is its measured share of candidates that passed every filter test (the shards' meta, all
passes so far); an object without a measurement takes its category's rate over every split. A pass that has still to
run over an object draws Binomial(32, p) passes per round of 32 hands until it has ``cap`` or has run its rounds, and
keeps min(cap, passes). The passes are those of the production script: pass 1 (seed 0, cap 10, 4 rounds) over the
530 base objects, pass 2 (seed 1; ``--pass2-cap``, ``--pass2-rounds``) over all train objects but the base objects
that pass 1 kept fewer than ``--pass2-skip-below`` grasps of (0 keeps them all; ``--write-skip-list`` writes their
ids, the list the production script reads from ``tools/synth_pass2_skip.txt``). The hours are the
rounds to run times ``--round-seconds``, the wall time of one round with 2 workers on the 2 cores. From the run log's
shard timestamps and the rounds the shards record (candidates / 32), a round took 11.4 s over train shards 31–51 of
pass 1 (545 rounds in 104 min, with other jobs on the cores at times), 10.0 s over the first four shards of pass 2
(176 rounds in 29 min) and 9.6 s over pass-2 shards 16–19 with the shared worker pool (149 rounds in 23.9 min,
2026-12-17: ``tools/synth_throughput.py docs/results/synth_logs/2026-12-17_train_pass2.log --from 15 --to 19``);
the default, 11.7 s, is at the slow end. Monte Carlo over ``--draws`` seeded draws; figures
are the mean and the 5th–95th percentiles.
"""

from __future__ import annotations

import argparse
import json
from collections import Counter, defaultdict
from pathlib import Path

import numpy as np

from c2g_core.data.store import list_shards, parse_shard_name, read_meta, read_npz
from c2g_core.objects.catalog import DEFAULT_CATALOG_PATH, object_kind, read_catalog

BASE_OBJECTS = 530
"""Pass 1 covers the first 530 train objects (the base catalog; the extension starts at pass 2)."""
HANDS_PER_ROUND = 32


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--root", type=Path, default=Path("assets/data/grasps"))
    ap.add_argument("--catalog", type=Path, default=DEFAULT_CATALOG_PATH)
    ap.add_argument("--draws", type=int, default=2000, help="Monte Carlo draws")
    ap.add_argument("--pass2-cap", type=int, default=20, help="grasps per object of pass 2 (--grasps-per-object)")
    ap.add_argument("--pass2-rounds", type=int, default=4, help="rounds of pass 2 (--max-rounds)")
    ap.add_argument(
        "--pass2-skip-below",
        type=int,
        default=3,
        help="leave out of pass 2 the base objects that pass 1 kept fewer than this many grasps of",
    )
    ap.add_argument(
        "--write-skip-list",
        type=Path,
        default=None,
        help="write the ids of the objects --pass2-skip-below leaves out here, one per line",
    )
    ap.add_argument("--round-seconds", type=float, default=11.7, help="wall seconds per round of 32 hands")
    ap.add_argument("--json", type=Path, default=None, help="also write the projection here")
    args = ap.parse_args()
    catalog = read_catalog(args.catalog)
    recipes = {r.object_id: r for rs in catalog.values() for r in rs}
    passed: Counter[str] = Counter()
    cands: Counter[str] = Counter()
    kept: Counter[str] = Counter()
    kept_pass1: Counter[str] = Counter()
    done: dict[int, set[str]] = defaultdict(set)
    for split in ("train", "val", "test"):
        for path in list_shards(args.root, split):
            seed = parse_shard_name(path.name)[2]
            for st in read_meta(read_npz(path))["stats"]:
                oid = st["object_id"]
                passed[oid] += st["reasons"].get("kept", 0)
                cands[oid] += st["candidates"]
                if split == "train":
                    kept[oid] += st["kept"]
                    kept_pass1[oid] += st["kept"] if seed == 0 else 0
                    done[seed].add(oid)
    cat_pass: Counter[str] = Counter()
    cat_cands: Counter[str] = Counter()
    for oid, n in cands.items():
        cat_pass[object_kind(recipes[oid])] += passed[oid]
        cat_cands[object_kind(recipes[oid])] += n
    train = catalog["train"]
    rate = np.array([
        passed[r.object_id] / cands[r.object_id] if cands[r.object_id]
        else cat_pass[object_kind(r)] / max(cat_cands[object_kind(r)], 1)
        for r in train
    ])  # fmt: skip
    skipped = [r.object_id for r in train[:BASE_OBJECTS] if kept_pass1[r.object_id] < args.pass2_skip_below]
    if args.write_skip_list is not None:
        args.write_skip_list.write_text(
            f"# Base train objects that pass 1 kept fewer than {args.pass2_skip_below} grasps of; pass 2 leaves them"
            f" out.\n# Written by: tools/synth_projection.py --pass2-skip-below {args.pass2_skip_below}"
            f" --write-skip-list {args.write_skip_list}\n" + "".join(f"{o}\n" for o in skipped)
        )
    rng = np.random.default_rng(0)
    totals = np.tile(np.array([kept[r.object_id] for r in train], dtype=np.int64), (args.draws, 1))
    rounds_run = np.zeros(args.draws)
    for seed, cap, rounds in ((0, 10, 4), (1, args.pass2_cap, args.pass2_rounds)):
        wanted = [k < BASE_OBJECTS if seed == 0 else r.object_id not in skipped for k, r in enumerate(train)]
        todo = np.array([w and r.object_id not in done[seed] for w, r in zip(wanted, train)])
        got = np.zeros((args.draws, int(todo.sum())), dtype=np.int64)
        for _ in range(rounds):
            active = got < cap
            rounds_run += active.sum(axis=1)
            got += np.where(active, rng.binomial(HANDS_PER_ROUND, rate[todo], size=got.shape), 0)
        totals[:, todo] += np.minimum(got, cap)
    grasps = totals.sum(axis=1)
    at10 = (totals >= 10).sum(axis=1)
    short = Counter()
    for k, r in enumerate(train):
        if np.mean(totals[:, k] >= 10) < 0.5:
            short[object_kind(r)] += 1
    pct = lambda a: [int(np.percentile(a, 5)), int(np.percentile(a, 95))]  # noqa: E731
    out = {
        "train_objects": len(train), "grasps_now": int(sum(kept.values())),
        "grasps_mean": float(grasps.mean()), "grasps_p5_p95": pct(grasps),
        "objects_ge10_mean": float(at10.mean()), "objects_ge10_p5_p95": pct(at10),
        "hours_mean": float(rounds_run.mean() * args.round_seconds / 3600),
        "pass2": {"cap": args.pass2_cap, "rounds": args.pass2_rounds, "skip_below": args.pass2_skip_below,
                  "skipped_objects": len(skipped)},
        "likely_short_of_10_by_category": dict(short.most_common()),
    }  # fmt: skip
    print(f"train: {out['grasps_now']} grasps now; after the remaining passes {grasps.mean():.0f} "
          f"({pct(grasps)[0]}–{pct(grasps)[1]}) grasps, {at10.mean():.0f} ({pct(at10)[0]}–{pct(at10)[1]}) of the "
          f"{len(train)} objects with ≥ 10; {out['hours_mean']:.1f} h")  # fmt: skip
    print("likely short of 10:", dict(short.most_common()))
    if args.json is not None:
        args.json.write_text(json.dumps(out, indent=1) + "\n")


if __name__ == "__main__":
    main()
