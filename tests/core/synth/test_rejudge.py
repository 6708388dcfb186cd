"""Re-judging stored grasps with the robust test, the robust synthesis filter, and reading with a hold-rate bar."""

from __future__ import annotations

import dataclasses
import shutil
from pathlib import Path

import numpy as np
import pytest

from c2g_core.data import store as gs
from c2g_core.scripts.data import SYNTH_PRESETS
from c2g_core.synth import run as synth_run
from c2g_core.synth.rejudge import REJUDGE_VERSION, RejudgeConfig, rejudge_shard
from tests.core.synth.test_synth import _small_test_objects

pytest.importorskip("pybullet")

FAST = RejudgeConfig(runs=2, workers=0, progress=False, min_hold_rate=0.0)  # every grasp gets its palm-out test


@pytest.fixture(scope="module")
def smoke_cfg() -> synth_run.SynthConfig:
    return dataclasses.replace(SYNTH_PRESETS["smoke"][1], split="test", object_ids=_small_test_objects(1),
                               shard="0/1", progress=False)  # fmt: skip


@pytest.fixture(scope="module")
def rejudged(tmp_path_factory, smoke_cfg) -> tuple[Path, Path]:
    """(the synthesised shard, a re-judged copy of it)."""
    out = tmp_path_factory.mktemp("grasps")
    original = synth_run.run_synth(dataclasses.replace(smoke_cfg, out=out))[0]
    copy_root = tmp_path_factory.mktemp("rejudged")
    copy = copy_root / "test" / original.name
    copy.parent.mkdir(parents=True)
    shutil.copy(original, copy)
    assert rejudge_shard(copy, FAST)
    return original, copy


def test_rejudging_adds_hold_rates_and_keeps_every_other_array(rejudged) -> None:
    original, copy = rejudged
    a, b = gs.read_npz(original), gs.read_npz(copy)
    k = len(a["object_id"])
    assert k >= 1
    for name in a:
        if name != "meta_json":
            assert a[name].tobytes() == b[name].tobytes() and a[name].dtype == b[name].dtype, name
    for name, (dt, shape) in gs.ROBUST_COLUMNS.items():
        assert b[name].shape == (k, *shape) and b[name].dtype == np.dtype(dt), name
    assert set(np.round(b["hold_rate"] * 2).tolist()) <= {0.0, 1.0, 2.0}  # 2 runs: 0, 1/2 or 1
    assert np.isfinite(b["hold_rate_palm"]).all()  # min_hold_rate 0: every grasp got its palm-out test
    meta_a, meta_b = gs.read_meta(a), gs.read_meta(b)
    assert meta_b.pop("rejudge") == {"version": REJUDGE_VERSION, "runs": 2, "seed": 0, "min_hold_rate": 0.0}
    assert meta_a == meta_b
    assert not (copy.parent.parent / ".partial" / "rejudge").exists() or not any(
        (copy.parent.parent / ".partial" / "rejudge").rglob("*.npz"))


def test_rejudging_twice_is_a_no_op_and_other_settings_are_refused(rejudged) -> None:
    _, copy = rejudged
    before = copy.read_bytes()
    assert rejudge_shard(copy, FAST) is False and copy.read_bytes() == before
    with pytest.raises(ValueError, match="re-judged with"):
        rejudge_shard(copy, dataclasses.replace(FAST, runs=3))


def test_verify_regenerates_a_rejudged_shard_byte_for_byte(rejudged) -> None:
    _, copy = rejudged
    assert synth_run.verify_shard(copy, workers=0, progress=False) == []


def test_readers_apply_a_hold_rate_bar_and_keep_shards_not_judged(rejudged, tmp_path) -> None:
    original, copy = rejudged
    root = copy.parent.parent
    cols = gs.load_split_grasps(root, "test", min_grasps=1, min_hold_rate=None)
    assert len(cols["object_id"]) == len(gs.read_npz(copy)["object_id"])
    bar = 0.5
    want = (cols["hold_rate"] >= bar) & (cols["hold_rate_palm"] >= bar)
    kept = gs.load_split_grasps(root, "test", min_grasps=1, min_hold_rate=bar)
    assert len(kept["object_id"]) == int(want.sum())
    test_bar = gs.grasp_set_min_hold_rate("test")  # the default: the test grasp set's own bar
    want_default = (cols["hold_rate"] >= test_bar) & (cols["hold_rate_palm"] >= test_bar)
    assert len(gs.load_split_grasps(root, "test", min_grasps=1)["object_id"]) == int(want_default.sum())
    plain = gs.load_split_grasps(original.parent.parent, "test", min_grasps=1, min_hold_rate=bar)
    assert len(plain["object_id"]) == len(gs.read_npz(original)["object_id"])  # not judged: kept, NaN columns
    assert np.isnan(plain["hold_rate"]).all()


def test_a_robust_synthesis_filter_stores_hold_rates_and_regenerates(smoke_cfg, tmp_path) -> None:
    robust = dataclasses.replace(smoke_cfg.filter, robust_runs=2, min_hold_rate=0.0)
    cfg = dataclasses.replace(smoke_cfg, out=tmp_path, filter=robust)
    path = synth_run.run_synth(cfg)[0]
    arr = gs.read_npz(path)
    assert set(gs.ALL_COLUMNS) <= set(arr)
    assert np.isfinite(arr["hold_rate"]).all() and np.isfinite(arr["sd_median_cm"]).all()
    assert synth_run.verify_shard(path, workers=0, progress=False) == []


def test_a_single_run_filter_records_the_settings_it_always_did(smoke_cfg) -> None:
    """Shards made before the robust test must still regenerate: their recorded settings have no robust fields."""
    plain = synth_run.content_config(smoke_cfg)
    assert not set(synth_run.ROBUST_FILTER_FIELDS) & set(plain["filter"])
    robust = dataclasses.replace(smoke_cfg, filter=dataclasses.replace(smoke_cfg.filter, robust_runs=8))
    assert set(synth_run.ROBUST_FILTER_FIELDS) <= set(synth_run.content_config(robust)["filter"])
    again = synth_run.config_from_meta({"version": synth_run.SYNTH_VERSION, "config": plain})
    assert synth_run.content_config(again) == plain and again.filter == smoke_cfg.filter


def test_a_shard_made_with_the_robust_filter_is_not_re_judged(smoke_cfg, tmp_path) -> None:
    robust = dataclasses.replace(smoke_cfg.filter, robust_runs=2, min_hold_rate=0.0)
    path = synth_run.run_synth(dataclasses.replace(smoke_cfg, out=tmp_path, filter=robust))[0]
    before = path.read_bytes()
    assert rejudge_shard(path, FAST) is False and path.read_bytes() == before
