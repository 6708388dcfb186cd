"""Yield of C2G-Synth per object category: how many candidates each filter test rejects, from the shards' meta.

    .venv/bin/python tools/synth_yield.py                       # all splits, markdown table
    .venv/bin/python tools/synth_yield.py --splits train --json /tmp/yield.json

Every shard records, per object, how many candidates were optimised and the first filter test each failed
(`meta_json` → `stats`). This adds them up per category (procedural categories; `pb_<name>` for the named
pybullet meshes, `blob` for random_urdfs), sorted by the kept share, so the card can say where the optimiser
and the filter part ways.
"""

from __future__ import annotations

import argparse
import json
from collections import Counter, defaultdict
from pathlib import Path

from c2g_core.data.store import list_shards, read_meta, read_npz
from c2g_core.objects.catalog import DEFAULT_CATALOG_PATH, object_kind, read_catalog
from c2g_core.synth.filter import REJECT_REASONS


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--splits", nargs="+", default=["train", "val", "test"])
    ap.add_argument("--root", type=Path, default=Path("assets/data/grasps"))
    ap.add_argument("--catalog", type=Path, default=DEFAULT_CATALOG_PATH)
    ap.add_argument("--json", type=Path, default=None, help="also write the counts here")
    args = ap.parse_args()
    recipes = {r.object_id: r for rs in read_catalog(args.catalog).values() for r in rs}
    reasons: dict[str, Counter[str]] = defaultdict(Counter)
    candidates: Counter[str] = Counter()
    objects: dict[str, set[str]] = defaultdict(set)
    for split in args.splits:
        for path in list_shards(args.root, split):
            for st in read_meta(read_npz(path))["stats"]:
                cat = object_kind(recipes[st["object_id"]])
                reasons[cat].update(st["reasons"])
                candidates[cat] += st["candidates"]
                objects[cat].add(st["object_id"])
    cats = sorted(candidates, key=lambda c: (reasons[c]["kept"] / candidates[c], c))
    cols = [r for r in REJECT_REASONS if any(reasons[c][r] for c in cats)]
    names = ["passed" if r == "kept" else r for r in cols]  # "kept" in the meta: passed every test
    print("| category | objects | candidates | " + " | ".join(f"{n} %" for n in names) + " |")
    print("|---|---:|---:|" + "---:|" * len(cols))
    for c in cats:
        shares = " | ".join(f"{100 * reasons[c][r] / candidates[c]:.1f}" for r in cols)
        print(f"| {c} | {len(objects[c])} | {candidates[c]} | {shares} |")
    total = sum(candidates.values())
    kept = sum(r["kept"] for r in reasons.values())
    print(f"\n{kept} of {total} candidates passed ({100 * kept / max(total, 1):.1f} %), splits {args.splits}")
    if args.json is not None:
        out = {c: {"objects": len(objects[c]), "candidates": candidates[c], "reasons": dict(reasons[c])} for c in cats}
        args.json.write_text(json.dumps(out, indent=1) + "\n")


if __name__ == "__main__":
    main()
