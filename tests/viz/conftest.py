"""Fixtures for the viewer tests: a tiny untrained engine (the shipped weights are not needed) and a mug."""

from __future__ import annotations

import pytest
import torch

from c2g_core.geometry import load_object
from c2g_core.hand import default_hand
from c2g_core.networks import ContactCVAE, ContactCVAEConfig, GraspNet, GraspNetConfig, PointNetEncoderConfig
from c2g_core.pipeline import GraspEngine

NUM_POINTS = 512


def tiny_engine(seed: int = 0, vivid: bool = True) -> GraspEngine:
    """An untrained engine with small networks: fast, deterministic, same interfaces as the shipped one.

    ``vivid`` amplifies the decoder's dependence on z (untrained, it decodes ~0.5 everywhere for every z), so that
    different latents give visibly different contact maps in screenshots.
    """

    def enc(channels: int) -> PointNetEncoderConfig:
        return PointNetEncoderConfig(in_channels=channels, widths=(16, 32, 64), input_transform=False)

    torch.manual_seed(seed)
    hand = default_hand()
    cvae = ContactCVAE(ContactCVAEConfig(latent_dim=8, condition_encoder=enc(3), posterior_encoder=enc(4),
                                         decoder_widths=(32, 16)))  # fmt: skip
    grasp = GraspNet(GraspNetConfig(encoder=enc(4), hidden_widths=(64, 64, 32, 32)), hand)
    engine = GraspEngine(hand, cvae, grasp, sdf_resolution=32)
    if vivid:
        d = cvae.decoder
        with torch.no_grad():
            d.object_in.weight[:, -cvae.latent_dim :].mul_(10.0)
            d.out.weight.mul_(30.0)
            mean = engine.decode_contact(load_object("mug", num_points=NUM_POINTS), engine.sample_latents(8, 99)).mean()
            d.out.bias.sub_(torch.logit(torch.tensor(float(mean))))
    return engine


@pytest.fixture(scope="session")
def engine() -> GraspEngine:
    return tiny_engine()


@pytest.fixture(scope="session")
def mug():
    return load_object("mug", num_points=NUM_POINTS)
