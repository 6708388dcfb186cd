"""GraspEngine end to end on untrained tiny networks (the shipped-weights checks live in the eval tests)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch

from c2g_core.geometry import load_object
from c2g_core.hand import default_hand
from c2g_core.networks import ContactCVAE, ContactCVAEConfig, GraspNet, GraspNetConfig, PointNetEncoderConfig
from c2g_core.pipeline import GraspEngine, SamplingConfig
from c2g_core.refine import RefineConfig
from c2g_core.structs import HandParams


def tiny_encoder(channels: int) -> PointNetEncoderConfig:
    return PointNetEncoderConfig(in_channels=channels, widths=(16, 32, 64), input_transform=False)


@pytest.fixture(scope="module")
def engine() -> GraspEngine:
    torch.manual_seed(0)
    hand = default_hand()
    cvae = ContactCVAE(ContactCVAEConfig(latent_dim=8, condition_encoder=tiny_encoder(3),
                                         posterior_encoder=tiny_encoder(4), decoder_widths=(32, 16)))  # fmt: skip
    grasp = GraspNet(GraspNetConfig(encoder=tiny_encoder(4), hidden_widths=(64, 64, 32, 32)), hand)
    return GraspEngine(hand, cvae, grasp)


@pytest.fixture(scope="module")
def mug():
    return load_object("mug", num_points=512)


def test_latents_decode_and_interpolate(engine: GraspEngine, mug) -> None:
    z = engine.sample_latents(3, seed=7)
    assert z.shape == (3, 8)
    np.testing.assert_array_equal(z, engine.sample_latents(3, seed=7))
    c = engine.decode_contact(mug, z)
    assert c.shape == (3, 512) and (c >= 0).all() and (c <= 1).all()
    zs = engine.interpolate(z[0], z[1], np.linspace(0, 1, 5))
    np.testing.assert_allclose(zs[0], z[0], atol=1e-6)
    np.testing.assert_allclose(zs[-1], z[1], atol=1e-6)
    sl = engine.interpolate(z[0], z[1], np.array([0.0, 0.5, 1.0]), method="slerp")
    np.testing.assert_allclose(sl[[0, 2]], z[:2], atol=1e-5)
    mu = engine.encode_contact(mug, c)
    assert mu.shape == (3, 8)


def test_synthesize_matches_the_npz_layout(engine: GraspEngine, mug) -> None:
    res = engine.synthesize(mug, k=2, seed=1, mode="pap", steps=3, candidates=1)
    v = engine.hand.num_verts
    assert res.hand_verts.shape == (2, v, 3) and res.hand_verts.dtype == np.float32
    assert res.hand_faces.shape[1] == 3 and res.hand_faces.max() < v
    assert res.global_orient.shape == (2, 3) and res.hand_pose.shape == (2, 45) and res.transl.shape == (2, 3)
    assert res.contact.shape == (2, 512) and res.points.shape == (512, 3)
    assert np.isfinite(res.hand_verts).all()
    # the vertices are the hand posed from the returned parameters
    from c2g_core.structs import HandParams

    again = engine.hand_vertices(HandParams.from_numpy(res.global_orient, res.hand_pose, res.transl))
    np.testing.assert_allclose(again, res.hand_verts, atol=1e-5)
    assert set(res.timings_s) == {"contact_s", "graspnet_s", "refine_s"}


def test_candidates_keep_the_best_ranked_hands(engine: GraspEngine, mug) -> None:
    """M·k hands are made from the same latents as k = M·k; the k kept are the best of them by the ranking."""
    from c2g_core.pipeline import SamplingConfig
    from c2g_core.refine.ranking import rank_grasps, score_grasps

    every = engine.synthesize(mug, k=6, seed=3, mode="pap", steps=3, candidates=1)
    kept = engine.synthesize(mug, SamplingConfig(rank_by="proxy"), k=2, seed=3, mode="pap", steps=3, candidates=3)
    assert kept.ranked_by == "proxy" and every.ranked_by is None
    order = rank_grasps(score_grasps(engine.hand, mug, every.hand_verts))
    np.testing.assert_allclose(kept.hand_verts, every.hand_verts[order[:2]], atol=1e-5)
    np.testing.assert_array_equal(kept.latents, every.latents[order[:2]])
    np.testing.assert_allclose(kept.contact, every.contact[order[:2]], atol=1e-6)
    assert kept.refined_blocks.shape == (2, 7) and kept.diverged.shape == (2,) and "rank_s" in kept.timings_s
    with pytest.raises(ValueError, match="candidates"):
        engine.synthesize(mug, k=2, candidates=0)


def test_candidates_ranked_in_simulation_keep_the_hands_that_hold(engine: GraspEngine, mug) -> None:
    from c2g_core.pipeline import SamplingConfig
    from c2g_core.refine.ranking import RankConfig, rank_grasps, score_grasps

    refine = dataclasses.replace(SamplingConfig().refine, mode="pap", steps=3)
    every = engine.synthesize(mug, SamplingConfig(num_grasps=6, seed=3, candidates=1, refine=refine))
    kept = engine.synthesize(mug, SamplingConfig(num_grasps=2, seed=3, candidates=3, refine=refine,
                                                 rank_by="simulation"))  # fmt: skip
    scores = score_grasps(engine.hand, mug, every.hand_verts, RankConfig(by="simulation"))
    order = rank_grasps(scores)
    np.testing.assert_allclose(kept.hand_verts, every.hand_verts[order[:2]], atol=1e-5)
    assert kept.ranked_by == "simulation"
    assert scores.hold_rate is not None and scores.hold_rate[order[0]] == scores.hold_rate.max()


def test_rank_runs_sets_the_simulations_per_candidate(engine: GraspEngine, mug) -> None:
    from c2g_core.pipeline import SamplingConfig
    from c2g_core.refine.ranking import RANK_PERTURB, RankConfig, rank_grasps, score_grasps

    refine = dataclasses.replace(SamplingConfig().refine, mode="pap", steps=3)
    every = engine.synthesize(mug, SamplingConfig(num_grasps=6, seed=3, candidates=1, refine=refine))
    kept = engine.synthesize(mug, SamplingConfig(num_grasps=2, seed=3, candidates=3, refine=refine,
                                                 rank_by="simulation", rank_runs=3))  # fmt: skip
    rank_cfg = RankConfig(by="simulation", perturb=dataclasses.replace(RANK_PERTURB, runs=3))
    scores = score_grasps(engine.hand, mug, every.hand_verts, rank_cfg)
    np.testing.assert_allclose(kept.hand_verts, every.hand_verts[rank_grasps(scores)[:2]], atol=1e-5)
    assert scores.hold_rate is not None
    np.testing.assert_allclose(scores.hold_rate * 3, np.round(scores.hold_rate * 3))  # shares of 3 runs
    with pytest.raises(ValueError, match="rank_runs"):
        engine.synthesize(mug, SamplingConfig(rank_runs=0), k=2, candidates=2)



def test_the_default_pipeline_is_ranked_in_simulation_and_one_candidate_the_papers(engine: GraspEngine, mug) -> None:
    from c2g_core.pipeline import DEFAULT_CANDIDATES, SamplingConfig

    assert DEFAULT_CANDIDATES > 1 and SamplingConfig().candidates == DEFAULT_CANDIDATES
    default = engine.synthesize(mug, k=2, seed=5, mode="pap", steps=2)
    ranked = engine.synthesize(mug, SamplingConfig(rank_by="simulation"), k=2, seed=5, mode="pap", steps=2,
                               candidates=DEFAULT_CANDIDATES)  # fmt: skip
    paper = engine.synthesize(mug, k=2, seed=5, mode="pap", steps=2, candidates=1)
    np.testing.assert_array_equal(default.hand_verts, ranked.hand_verts)
    assert default.ranked_by == "simulation" and paper.ranked_by is None  # pybullet is installed with the dev extras
    assert "rank_s" in default.timings_s and "rank_s" not in paper.timings_s


def test_without_pybullet_the_default_ranks_by_the_proxy_and_says_so(engine: GraspEngine, mug, monkeypatch,
                                                                      caplog) -> None:  # fmt: skip
    import c2g_core.refine.ranking as ranking
    from c2g_core.pipeline import SamplingConfig

    monkeypatch.setattr(ranking, "simulation_available", lambda: False)
    ranking._warn_no_simulation.cache_clear()
    with caplog.at_level("WARNING", logger="c2g_core.refine.ranking"):
        default = engine.synthesize(mug, k=2, seed=5, mode="pap", steps=2, candidates=3)
    assert default.ranked_by == "proxy"
    assert any("pybullet is not installed" in r.getMessage() and "[sim]" in r.getMessage() for r in caplog.records)
    proxy = engine.synthesize(mug, SamplingConfig(rank_by="proxy"), k=2, seed=5, mode="pap", steps=2, candidates=3)
    np.testing.assert_array_equal(default.hand_verts, proxy.hand_verts)
    assert ranking.resolve_rank_by("simulation") == "simulation"  # an explicit choice is never changed


def test_refine_config_steps_and_mode_are_not_overridden(engine: GraspEngine, mug) -> None:
    contact = engine.decode_contact(mug, engine.sample_latents(2, seed=1))
    params = engine.predict_grasp(mug, contact).params
    res = engine.refine(mug, contact, params, cfg=RefineConfig(steps=3, mode="global"))
    assert res.trajectory is not None and res.trajectory.num_steps == 3
    assert res.active_blocks.all()  # global: every block is optimised
    explicit = engine.refine(mug, contact, params, steps=2, mode="pap", cfg=RefineConfig(steps=3, mode="global"))
    assert explicit.trajectory is not None and explicit.trajectory.num_steps == 2  # explicit arguments win
    default = engine.refine(mug, contact, params, steps=1)
    assert default.trajectory is not None and default.trajectory.num_steps == 1


def test_latent_directions_load_with_the_weights_and_move_a_code(tmp_path) -> None:
    from safetensors.torch import save_file

    from c2g_core.pipeline import LATENT_DIRECTIONS_FILE, LatentDirections, load_latent_directions

    assert load_latent_directions(tmp_path) is None  # absent: no sliders, nothing breaks
    dirs = np.linalg.qr(np.random.default_rng(0).normal(size=(6, 3)))[0].T  # 3 orthonormal rows in 6-D
    save_file({"mean": torch.zeros(6), "directions": torch.as_tensor(dirs, dtype=torch.float32).contiguous(),
               "std": torch.tensor([2.0, 1.0, 0.5])}, str(tmp_path / LATENT_DIRECTIONS_FILE))  # fmt: skip
    got = load_latent_directions(tmp_path)
    assert isinstance(got, LatentDirections) and got.directions.shape == (3, 6)
    off = got.offset(np.array([1.0, 0.0, -2.0]))
    np.testing.assert_allclose(off, 2.0 * dirs[0] - 1.0 * dirs[2], atol=1e-6)
    np.testing.assert_allclose(got.directions @ off, [2.0, 0.0, -1.0], atol=1e-6)  # steps × std along each


def test_the_shipped_latent_directions_match_the_shipped_contact_cvae() -> None:
    from c2g_core.pipeline import load_latent_directions

    got = load_latent_directions()
    engine = GraspEngine.from_pretrained()
    assert got is not None and engine.latent_directions is not None
    assert got.mean.shape == (engine.latent_dim,) and got.directions.shape[1] == engine.latent_dim
    np.testing.assert_allclose(got.directions @ got.directions.T, np.eye(len(got.std)), atol=1e-5)
    assert (np.diff(got.std) <= 1e-6).all() and got.std[-1] > 0  # leading directions first


def test_predict_hypotheses_returns_every_hand_and_graspnets_pick(engine: GraspEngine, mug) -> None:
    import dataclasses

    torch.manual_seed(3)
    multi = GraspEngine(engine.hand, engine.cvae, GraspNet(dataclasses.replace(engine.graspnet.cfg, hypotheses=3),
                                                            engine.hand))  # fmt: skip
    contact = multi.decode_contact(mug, multi.sample_latents(2, seed=0))
    every, best = multi.predict_hypotheses(mug, contact)
    assert every.vertices.shape == (6, engine.hand.num_verts, 3) and best.shape == (2,)
    picked = multi.predict_grasp(mug, contact).vertices
    for k in range(2):
        np.testing.assert_allclose(every.vertices[3 * k + best[k]], picked[k], atol=1e-6)
    one, best1 = engine.predict_hypotheses(mug, contact)
    assert engine.num_hypotheses == 1 and (best1 == 0).all()
    np.testing.assert_allclose(one.vertices, engine.predict_grasp(mug, contact).vertices, atol=1e-6)


def test_the_sampling_prior_reaches_the_latent_codes(engine: GraspEngine, mug) -> None:
    from c2g_core.networks.latent_prior import TrainingCodes
    from c2g_core.pipeline import SamplingConfig

    engine.training_codes = TrainingCodes(mu=np.full((1, 8), 3.0, np.float32), std=np.zeros((1, 8), np.float32))
    try:
        codes = engine.synthesize(mug, SamplingConfig(num_grasps=2, seed=1, candidates=1, prior="training-codes"),
                                  mode="none")  # fmt: skip
        paper = engine.synthesize(mug, SamplingConfig(num_grasps=2, seed=1, candidates=1), mode="none")
    finally:
        engine.training_codes = None
    expected = engine.decode_contact(mug, np.full((2, 8), 3.0, np.float32))
    np.testing.assert_allclose(codes.contact, expected, atol=1e-6)
    assert not np.allclose(paper.contact, expected)


def test_the_neighbours_prior_draws_the_codes_of_the_training_object_most_like_the_grasped_one(
    engine: GraspEngine, mug
) -> None:
    from c2g_core.networks.latent_prior import TrainingCodes
    from c2g_core.pipeline import SamplingConfig

    feature = engine._prepare(mug).condition.global_feat[0].float().numpy()
    unit = feature / np.linalg.norm(feature)
    other = np.roll(unit, 1)  # a different direction: a dissimilar training object
    engine.training_codes = TrainingCodes(
        mu=np.stack([np.full(8, 3.0), np.full(8, -3.0)]).astype(np.float32), std=np.zeros((2, 8), np.float32),
        object_index=np.array([1, 0]), object_feature=np.stack([unit, other]).astype(np.float32),
    )  # fmt: skip
    try:
        cfg = SamplingConfig(num_grasps=2, seed=1, candidates=1, prior="neighbours")
        with pytest.MonkeyPatch.context() as mp:
            mp.setattr("c2g_core.networks.latent_prior.NEIGHBOUR_OBJECTS", 1)
            got = engine.synthesize(mug, cfg, mode="none")
    finally:
        engine.training_codes = None
    # the mug's own feature is object 0, the only map of which is code 1 (μ = −3)
    np.testing.assert_allclose(got.latents, np.full((2, 8), -3.0), atol=1e-6)



def test_synthesize_in_two_processes_gives_the_hands_of_one_and_keeps_the_helpers(engine: GraspEngine, mug) -> None:
    one = engine.synthesize(mug, SamplingConfig(num_grasps=3, seed=4, candidates=1, refine=RefineConfig(steps=8)))
    split = SamplingConfig(num_grasps=3, seed=4, candidates=1, refine=RefineConfig(steps=8, processes=2))
    try:
        two = engine.synthesize(mug, split)
        pool = engine.refine_pool(2)
        assert pool is not None and pool.processes == 2
        again = engine.synthesize(mug, split)
        assert engine.refine_pool(2) is pool  # kept, not restarted
        start = HandParams.from_numpy(one.global_orient, one.hand_pose, one.transl)
        recorded = engine.refine(mug, one.contact, start, record=True, cfg=split.refine)
        assert recorded.trajectory is not None  # a recorded refinement stays in this process
    finally:
        engine.close()
    for res in (two, again):
        np.testing.assert_allclose(res.hand_pose, one.hand_pose, atol=1e-6, rtol=0)
        np.testing.assert_allclose(res.transl, one.transl, atol=1e-7, rtol=0)
    assert engine.refine_pool(1) is None
