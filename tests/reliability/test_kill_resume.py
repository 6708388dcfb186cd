"""Long jobs survive SIGKILL at a random moment: no corrupted file, at most the work since the last checkpoint or
per-object partial file redone, and the resumed result bit-identical to an uninterrupted run with the same seed.

Each test starts the uninterrupted reference run and the victim together (subprocesses, the real commands), kills the
victim at a moment drawn from a seeded RNG once it has started working, inspects what it left, and reruns it.
``c2g eval`` keeps no resumable state (it recomputes its table in one go), so it has no test here.
"""

from __future__ import annotations

import os
import random
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import torch

from c2g_core import checkpoint as ckpt
from c2g_core.data import store as gs

REPO = Path(__file__).resolve().parents[2]
ENV = {**os.environ, "PYTHONUNBUFFERED": "1", "OMP_NUM_THREADS": "1"}


def _start(args: list[str], log: Path) -> subprocess.Popen:
    f = open(log, "w")  # noqa: SIM115 - closed by the OS when the child exits
    return subprocess.Popen([sys.executable, "-m", *args], stdout=f, stderr=subprocess.STDOUT, cwd=REPO, env=ENV)


def _wait_until(cond, proc: subprocess.Popen, timeout: float, what: str) -> None:
    end = time.monotonic() + timeout
    while not cond():
        assert proc.poll() is None, f"the run ended before {what}"
        assert time.monotonic() < end, f"timed out waiting for {what}"
        time.sleep(0.05)


def _kill(proc: subprocess.Popen) -> None:
    proc.send_signal(signal.SIGKILL)
    assert proc.wait(30) == -signal.SIGKILL


def _run(args: list[str], log: Path, timeout: float = 240) -> str:
    proc = _start(args, log)
    assert proc.wait(timeout) == 0, log.read_text()[-3000:]
    return log.read_text()


# ---------------------------------------------------------------------- c2g data synth
SYNTH = ["c2g_core.scripts.data", "synth", "smoke", "--split", "test", "--limit-objects", "3", "--no-progress"]


def test_synth_killed_at_a_random_moment_resumes_to_the_same_shard(tmp_path) -> None:
    rng = random.Random(8)
    ref_out, out = tmp_path / "ref", tmp_path / "run"
    ref = _start([*SYNTH, "--out", str(ref_out)], tmp_path / "ref.log")
    victim = _start([*SYNTH, "--out", str(out)], tmp_path / "victim.log")
    partial = out / ".partial" / "test" / "shard_000_of_001"
    _wait_until((partial / "config.json").is_file, victim, 120, "the synthesis to start")
    delay = rng.uniform(0.5, 6.0)
    time.sleep(delay)
    _kill(victim)
    shard = gs.shard_path(out, "test", 0, 1)
    assert not shard.exists(), f"the kill after {delay:.1f} s came too late to land mid-run"
    done_before = sorted(p.stem for p in partial.glob("*.npz"))
    for p in partial.glob("*.npz"):  # every per-object checkpoint left by the kill is complete
        gs.read_npz(p)
    assert len(done_before) < 3

    log = _run([*SYNTH, "--out", str(out)], tmp_path / "resume.log")
    redone = sorted(set(re.findall(r"object (\S+): kept", log)))
    objects = gs.read_meta(gs.read_npz(shard))["objects"]
    assert len(objects) == 3
    assert not set(redone) & set(done_before), "finished objects were synthesised again"
    assert sorted(redone + done_before) == sorted(objects)

    assert ref.wait(240) == 0, (tmp_path / "ref.log").read_text()[-3000:]
    a, b = gs.read_npz(gs.shard_path(ref_out, "test", 0, 1)), gs.read_npz(shard)
    assert a.keys() == b.keys()
    for k in a:
        assert a[k].dtype == b[k].dtype and np.array_equal(a[k], b[k], equal_nan=a[k].dtype.kind == "f"), k
    assert gs.shard_path(ref_out, "test", 0, 1).read_bytes() == shard.read_bytes()
    assert not partial.exists() and not list(out.rglob("*.tmp"))
    print(f"synth: killed after {delay:.2f} s with {len(done_before)}/3 objects done; redone {redone}")


# ---------------------------------------------------------------------- c2g train contact
EVERY = 5
TRAIN = ["c2g_core.scripts.train", "contact", "smoke", "--trainer.epochs", "100", "--trainer.max-steps", "60",
         "--trainer.checkpoint-every", str(EVERY), "--trainer.val-every", "1000", "--trainer.threads", "1"]  # fmt: skip


def _log_rows(path: Path) -> list[list[str]]:
    if not path.is_file():
        return []
    lines = path.read_text().split("\n")
    return [ln.split(",") for ln in lines[1:-1]]  # complete lines only (the last may be half-written)


def test_training_killed_at_a_random_moment_resumes_bit_identically(tmp_path) -> None:
    rng = random.Random(5)
    ref_out, out = tmp_path / "ref", tmp_path / "run"
    ref = _start([*TRAIN, "--out", str(ref_out)], tmp_path / "ref.log")
    victim = _start([*TRAIN, "--out", str(out)], tmp_path / "victim.log")
    # The moment is drawn in steps (then a fraction of a step), not seconds, so it lands mid-run on any machine.
    kill_step = rng.randint(3, 45)
    _wait_until(lambda: len(_log_rows(out / "train_log.csv")) >= kill_step, victim, 120, f"step {kill_step}")
    delay = rng.uniform(0.0, 0.05)
    time.sleep(delay)
    _kill(victim)
    rows_at_kill = len(_log_rows(out / "train_log.csv"))
    assert 0 < rows_at_kill < 60 and not (out / "model.safetensors").exists(), "the kill did not land mid-run"
    found = sorted(out.rglob("*.safetensors"))
    for p in found:  # every checkpoint left behind loads
        c = ckpt.load_checkpoint(p)
        assert all(bool(torch.isfinite(t).all()) for t in c.model_state.values() if t.is_floating_point())
    latest = ckpt.latest_checkpoint(out / "checkpoints")
    saved_step = ckpt.load_checkpoint(latest).step if latest is not None else 0
    assert rows_at_kill - saved_step <= EVERY, "more than one checkpoint interval of work was lost"

    log = _run([*TRAIN, "--out", str(out), "--resume"], tmp_path / "resume.log")
    if latest is not None:
        assert f"at step {saved_step}" in log
    steps = [int(r[0]) for r in _log_rows(out / "train_log.csv")]
    assert steps == list(range(1, 61)), "the log must hold each step once after the resume"

    assert ref.wait(240) == 0, (tmp_path / "ref.log").read_text()[-3000:]
    for name in ("model.safetensors", "checkpoints/step_00000060.safetensors"):
        a, b = ckpt.load_checkpoint(ref_out / name), ckpt.load_checkpoint(out / name)
        assert a.model_state.keys() == b.model_state.keys() and a.step == b.step == 60
        for k in a.model_state:
            assert torch.equal(a.model_state[k], b.model_state[k]), f"{name}: {k}"
        if a.optimizer_state is not None:
            for i, st in a.optimizer_state["state"].items():
                for key, t in st.items():
                    assert torch.equal(t, b.optimizer_state["state"][i][key]), f"{name}: optim {i}.{key}"
    header = (ref_out / "train_log.csv").read_text().split("\n")[0].split(",")
    cols = [header.index(c) for c in header if c not in ("samples_per_s", "step_s")]
    ra, rb = _log_rows(ref_out / "train_log.csv"), _log_rows(out / "train_log.csv")
    assert [[r[i] for i in cols] for r in ra] == [[r[i] for i in cols] for r in rb], "logged losses differ"
    print(f"train: killed {delay:.3f} s after step {kill_step}, at step {rows_at_kill}, resumed from step {saved_step}")
