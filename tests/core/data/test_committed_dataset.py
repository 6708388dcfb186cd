"""The committed C2G-Synth shards meet the dataset issue's size bars (read from assets/data/grasps)."""

from __future__ import annotations

from pathlib import Path

import pytest

from c2g_core.data.stats import summarize_split
from c2g_core.data.store import DEFAULT_MIN_HOLD_RATE
from c2g_core.objects.catalog import DEFAULT_CATALOG_PATH, read_catalog

ROOT = Path(__file__).resolve().parents[3] / "assets" / "data" / "grasps"
HARD_CATEGORIES = ("box", "can", "jar", "fruit", "camera")
"""What a static hand cannot hold in the filter's simulation (dataset card, "Why boxes, jars, cans and fruit …")."""


def test_train_grasp_set_has_10000_grasps_at_the_robust_bar_and_500_objects_with_10() -> None:
    r = summarize_split(ROOT, "train", DEFAULT_CATALOG_PATH)
    assert r["grasp_set_min_hold_rate"] == DEFAULT_MIN_HOLD_RATE  # the counts below are of the grasps at the bar
    assert r["grasp_set"]["grasps"] >= 10_000 and r["objects_with_at_least"]["10"] >= 500
    assert r["robust"]["judged"] == r["grasps"]  # every stored train grasp was judged by the robust test


@pytest.mark.parametrize("split", ["val", "test"])
def test_held_out_grasp_sets_have_20_per_object_and_leave_out_only_the_hard_categories(split: str) -> None:
    r = summarize_split(ROOT, split, DEFAULT_CATALOG_PATH)
    gset = r["grasp_set"]
    assert gset["min_grasps"] == 20 and gset["objects"] == r["objects_with_at_least"]["20"]
    assert gset["objects"] >= 0.8 * r["catalog_objects"]
    recipes = {x.object_id: x for x in read_catalog(DEFAULT_CATALOG_PATH)[split]}
    assert all(recipes[o].category in HARD_CATEGORIES for o in gset["left_out"]), gset["left_out"]
