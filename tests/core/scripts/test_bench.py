"""`c2g bench --quick`: every item runs once on tiny inputs and the comparisons agree (no timing assertions)."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from c2g_core.scripts.bench import ALL_ITEMS, BenchConfig, run_bench, summary_lines


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench")
    return out, run_bench(BenchConfig(quick=True, out=out))


def test_quick_bench_writes_every_item(report) -> None:
    out, rep = report
    on_disk = json.loads((out / "bench.json").read_text())
    assert set(on_disk["items"]) == set(ALL_ITEMS)
    assert on_disk["meta"]["quick"] is True and "random" in on_disk["meta"]["weights"]
    gen = on_disk["items"]["generate"]
    assert {"K=1", "K=2"} <= set(gen) and gen["K=2"]["median_s"] > 0
    train = on_disk["items"]["training"]
    for net in ("ContactCVAE", "GraspNet"):  # quick: the smoke preset, timed once with its amp setting
        (key,) = [k for k in train if k.startswith(f"{net}/cpu/")]
        assert train[key]["samples_per_s"] > 0 and train[key]["amp_auto"] is True
    rank = on_disk["items"]["ranking"]  # quick: 1 grasp from 2 candidates, each way
    assert {"paper", "ranked", "sim_ranked"} <= set(rank) and rank["candidates"] == 2
    assert rank["paper"]["rank_s"] == 0.0 and rank["sim_ranked"]["rank_s"] > 0 and rank["sim_ranked_vs_paper"] > 0
    slider = on_disk["items"]["slider_step"]
    assert slider["core"]["median_s"] > 0
    if "viewer" in slider:  # benchmarks/bench_viewer.py ran (source checkout with viser)
        assert slider["viewer"]["cold"]["median_s"] > 0
    else:
        assert "note" in slider
    assert len(summary_lines(rep)) > len(ALL_ITEMS)


def test_comparisons_give_the_same_values(report) -> None:
    _, rep = report
    items = rep["items"]
    pen = items["penetration"]
    assert pen["ratio"] > 0 and pen["max_vol_diff_voxels"] <= 1.0 and pen["max_depth_diff_cm"] < 1e-3
    assert pen["mean_vol_cm3"] > 0  # the test hands do penetrate
    check = items["check_grasp"]
    assert check["cold_vhacd"]["median_s"] > 0 and check["cached_vhacd"]["median_s"] > 0
    pap = items["pap_batched"]
    assert pap["ratio"] > 0 and pap["max_abs_param_diff"] < 1e-4
    assert pap["threads_max_abs_param_diff"] < 1e-4 and pap["lists_max_abs_param_diff"] == 0.0  # the lists are exact
    hand = items["hand_layer"]
    if "smplx" in hand:
        assert hand["max_abs_diff_m"] < 1e-5 and hand["ratio"] > 0
    else:
        assert "smplx" in hand["note"]


def test_cli_help() -> None:
    out = subprocess.run([sys.executable, "-m", "c2g_core.scripts.bench", "--help"], capture_output=True, text=True,
                         check=True).stdout  # fmt: skip
    assert "--quick" in out and "--items" in out
