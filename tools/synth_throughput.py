"""Throughput of a C2G-Synth run, from its log and the shards it wrote.

    .venv/bin/python tools/synth_throughput.py docs/results/synth_logs/2026-12-17_train_pass2.log --from 15 --to 19

Reads the ``wrote <shard> (<n> grasps)`` and ``object <id>: ... in <s> s`` lines of a `tools/run_c2g_synth.sh` log
(`c2g_core.synth.run`'s INFO lines), and the rounds each shard records (candidates / 32 hands). For the shards
written after the shard ``--from`` up to and including ``--to`` (same split and pass) it prints the wall time
between the two writes, the grasps and rounds in between, grasps per hour and seconds per round (the figure
`tools/synth_projection.py --round-seconds` takes). Per shard it prints the wall time since the previous write and
the object-seconds of its objects divided by ``--workers``, which is what the wall time would be with no worker idle.
"""

from __future__ import annotations

import argparse
import re
from datetime import datetime
from pathlib import Path

from c2g_core.data.store import read_meta, read_npz

WROTE = re.compile(r"^(\S+ \S+) INFO c2g_core\.data\.synth_run: wrote (\S+) \((\d+) grasps\)")
OBJECT = re.compile(r"INFO c2g_core\.data\.synth_run: object (\S+): kept \d+ of \d+ candidates in (\d+) s")
SHARD_INDEX = re.compile(r"shard_(\d+)_of_")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("log", type=Path, help="run log (INFO lines of c2g_core.synth.run)")
    ap.add_argument("--from", dest="first", type=int, required=True, help="shard whose write starts the window")
    ap.add_argument("--to", dest="last", type=int, required=True, help="last shard of the window")
    ap.add_argument("--workers", type=int, default=2, help="worker processes of the run")
    ap.add_argument("--hands", type=int, default=32, help="hands per round (--hands-per-object)")
    args = ap.parse_args()
    writes: dict[int, tuple[datetime, Path, int]] = {}
    seconds: dict[str, int] = {}
    for line in args.log.read_text().splitlines():
        if m := WROTE.match(line):
            t = datetime.strptime(m.group(1), "%Y-%m-%d %H:%M:%S,%f")
            writes[int(SHARD_INDEX.search(m.group(2)).group(1))] = (t, Path(m.group(2)), int(m.group(3)))
        elif m := OBJECT.search(line):
            seconds[m.group(1)] = int(m.group(2))
    missing = [i for i in range(args.first, args.last + 1) if i not in writes]
    if missing:
        raise SystemExit(f"{args.log}: no 'wrote' line for shard(s) {missing}")
    grasps = rounds = 0
    for i in range(args.first + 1, args.last + 1):
        t, path, n = writes[i]
        stats = read_meta(read_npz(path))["stats"]
        r = sum(st["candidates"] for st in stats) // args.hands
        busy = sum(seconds.get(st["object_id"], 0) for st in stats) / args.workers
        wall = (t - writes[i - 1][0]).total_seconds()
        print(f"shard {i}: {n} grasps, {r} rounds, {wall:.0f} s since shard {i - 1}, "
              f"{busy:.0f} s of object time per worker")  # fmt: skip
        grasps, rounds = grasps + n, rounds + r
    span = (writes[args.last][0] - writes[args.first][0]).total_seconds()
    print(f"shards {args.first + 1}-{args.last}: {grasps} grasps and {rounds} rounds in {span / 60:.1f} min: "
          f"{grasps / span * 3600:.0f} grasps/h, {span / rounds:.1f} s per round")  # fmt: skip


if __name__ == "__main__":
    main()
