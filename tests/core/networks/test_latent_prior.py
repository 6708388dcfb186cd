"""The latent priors: the paper's N(0, I) and the posterior codes of training maps."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from safetensors.torch import save_file

from c2g_core.networks.latent_prior import TRAINING_CODES_FILE, TrainingCodes, load_training_codes, sample_codes


def test_the_standard_prior_is_the_seeded_normal_draw() -> None:
    z = sample_codes("standard", 5, 3, 8, None)
    np.testing.assert_array_equal(z, torch.randn(5, 8, generator=torch.Generator().manual_seed(3)).numpy())


def test_training_codes_draw_a_stored_posterior_per_code() -> None:
    mu = np.arange(12, dtype=np.float32).reshape(4, 3) * 10
    exact = TrainingCodes(mu=mu, std=np.zeros_like(mu))
    z = sample_codes("training-codes", 64, 7, 3, exact)
    assert z.shape == (64, 3)
    rows = {tuple(r) for r in z.tolist()}
    assert rows <= {tuple(r) for r in mu.tolist()} and len(rows) == 4  # every draw is one of the codes
    np.testing.assert_array_equal(z, sample_codes("training-codes", 64, 7, 3, exact))  # seeded
    noisy = TrainingCodes(mu=np.zeros((1, 3), np.float32), std=np.full((1, 3), 2.0, np.float32))
    spread = sample_codes("training-codes", 4000, 0, 3, noisy)
    np.testing.assert_allclose(spread.std(0), 2.0, rtol=0.05)  # μ_i + σ_i ε


def test_missing_codes_are_a_one_line_error_that_names_the_file() -> None:
    with pytest.raises(ValueError, match=TRAINING_CODES_FILE):
        sample_codes("training-codes", 2, 0, 3, None)


def test_codes_load_from_a_weights_folder(tmp_path) -> None:
    assert load_training_codes(tmp_path / TRAINING_CODES_FILE) is None
    save_file({"mu": torch.ones(2, 3), "std": torch.full((2, 3), 0.5)}, str(tmp_path / TRAINING_CODES_FILE))
    got = load_training_codes(tmp_path / TRAINING_CODES_FILE)
    assert got is not None and got.mu.shape == (2, 3) and float(got.std[0, 0]) == 0.5


def test_the_shipped_codes_match_the_shipped_contact_cvae() -> None:
    from c2g_core.pipeline import GraspEngine

    engine = GraspEngine.from_pretrained()
    codes = engine.training_codes
    assert codes is not None and codes.mu.shape[1] == engine.latent_dim and (codes.std > 0).all()
    z = engine.sample_latents(3, 0, "training-codes")
    assert z.shape == (3, engine.latent_dim) and not np.allclose(z, engine.sample_latents(3, 0))


def _codes_of_objects() -> TrainingCodes:
    """Six codes of three objects (two each) whose features point along x, y and z."""
    mu = np.repeat(np.arange(3, dtype=np.float32)[:, None] * 10, 2, 0) + np.tile([[0.0], [1.0]], (3, 1))
    feature = np.eye(3, dtype=np.float32)
    return TrainingCodes(mu=np.repeat(mu, 2, 1).astype(np.float32), std=np.zeros((6, 2), np.float32),
                         object_index=np.repeat(np.arange(3), 2), object_feature=feature)  # fmt: skip


def test_neighbours_draw_only_the_maps_of_the_most_similar_training_objects() -> None:
    codes = _codes_of_objects()
    feature = np.array([0.2, 0.1, 3.0])  # closest to object 2 (z), then object 0 (x)
    np.testing.assert_array_equal(codes.nearest_objects(feature, 2), [2, 0])
    z = codes.sample_near(feature, 200, torch.Generator().manual_seed(0), neighbours=1)
    assert set(z[:, 0].tolist()) == {20.0, 21.0}  # both maps of object 2, and only those
    every = sample_codes("neighbours", 200, 5, 2, codes, object_feature=feature)
    assert set(every[:, 0].tolist()) == {0.0, 1.0, 10.0, 11.0, 20.0, 21.0}  # 8 neighbours: all three objects here
    np.testing.assert_array_equal(every, sample_codes("neighbours", 200, 5, 2, codes, object_feature=feature))
    two = sample_codes("neighbours", 200, 5, 2, codes, object_feature=feature, neighbours=2)
    assert set(two[:, 0].tolist()) == {0.0, 1.0, 20.0, 21.0}  # objects 2 and 0, not 1
    with pytest.raises(ValueError, match="at least 1"):
        sample_codes("neighbours", 2, 0, 2, codes, object_feature=feature, neighbours=0)


def test_neighbours_without_the_codes_objects_say_how_to_make_them() -> None:
    plain = TrainingCodes(mu=np.zeros((2, 3), np.float32), std=np.ones((2, 3), np.float32))
    with pytest.raises(ValueError, match="--codes all"):
        sample_codes("neighbours", 2, 0, 3, plain, object_feature=np.ones(4))
    with pytest.raises(ValueError, match="feature"):
        sample_codes("neighbours", 2, 0, 3, _codes_of_objects())


def test_codes_with_objects_round_trip_through_the_file(tmp_path) -> None:
    c = _codes_of_objects()
    save_file({"mu": torch.as_tensor(c.mu), "std": torch.as_tensor(c.std),
               "object_index": torch.as_tensor(c.object_index.astype(np.int32)),
               "object_feature": torch.as_tensor(c.object_feature)}, str(tmp_path / TRAINING_CODES_FILE))  # fmt: skip
    got = load_training_codes(tmp_path / TRAINING_CODES_FILE)
    assert got is not None and got.object_index is not None and got.object_feature is not None
    np.testing.assert_array_equal(got.object_index, c.object_index)
    np.testing.assert_array_equal(got.nearest_objects(np.array([0.0, 1.0, 0.0]), 1), [1])


def test_auto_is_neighbours_only_where_the_codes_carry_their_objects() -> None:
    from c2g_core.networks.latent_prior import resolve_prior

    plain = TrainingCodes(mu=np.zeros((2, 3), np.float32), std=np.ones((2, 3), np.float32))
    assert resolve_prior("auto", _codes_of_objects()) == "neighbours"
    assert resolve_prior("auto", plain) == "standard" and resolve_prior("auto", None) == "standard"
    assert resolve_prior("training-codes", plain) == "training-codes"  # a named prior is kept


def test_the_papers_pipeline_is_one_call_from_any_sampling_config() -> None:
    from c2g_core.pipeline import SamplingConfig, paper_pipeline
    from c2g_core.refine import RefineConfig

    mine = SamplingConfig(num_grasps=5, seed=3, candidates=8, prior="neighbours",
                          refine=RefineConfig(steps=50, w_touch=2.0, w_hand_sdf=0.4))  # fmt: skip
    paper = paper_pipeline(mine)
    assert (paper.candidates, paper.prior, paper.num_grasps, paper.seed) == (1, "standard", 5, 3)
    assert paper.refine == RefineConfig(steps=50)  # the paper's losses, the other settings kept


def test_the_shipped_neighbours_prior_gives_the_mug_fuller_maps_than_the_standard_normal() -> None:
    from c2g_core.geometry import load_object
    from c2g_core.pipeline import GraspEngine

    engine = GraspEngine.from_pretrained()
    codes = engine.training_codes
    assert codes is not None and codes.object_index is not None and codes.object_feature is not None
    assert codes.object_feature.shape[1] == engine.cvae.condition_encoder.global_dim
    assert set(np.unique(codes.object_index)) == set(range(len(codes.object_feature)))  # every object has maps
    np.testing.assert_allclose(np.linalg.norm(codes.object_feature, axis=1), 1.0, atol=1e-5)
    mug = load_object("mug")
    size = {p: (engine.decode_contact(mug, engine.sample_latents(16, 0, p, mug)) >= 0.5).sum(1)
            for p in ("standard", "neighbours")}  # fmt: skip
    assert (size["neighbours"] >= 10).all() and (size["standard"] < 10).sum() >= 3  # no near-empty map, against 5
    assert np.median(size["neighbours"]) > 2 * np.median(size["standard"])  # 161 against 53 points
    assert engine.resolve_prior("auto") == "neighbours"
    nearest = engine.sample_latents(16, 0, "neighbours", mug, neighbours=1)
    pool = np.isin(codes.object_index, codes.nearest_objects(engine._prepare(mug).condition.global_feat[0].numpy(), 1))
    gap = np.abs(nearest[:, None] - codes.mu[pool][None]) / codes.std[pool][None]
    assert (gap.max(-1).min(-1) < 6).all()  # each code lies near a map of the one nearest training object
