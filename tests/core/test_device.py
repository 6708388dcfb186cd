"""``--device``: resolution and errors, and the pipeline on a GPU against the CPU (where torch sees one)."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from c2g_core.device import resolve_device
from c2g_core.errors import UserInputError
from c2g_core.geometry import load_object
from c2g_core.pipeline import EngineConfig, GraspEngine, load_engine

HAS_CUDA = torch.cuda.is_available()


def test_cpu_and_auto_resolve_without_a_gpu_question() -> None:
    assert resolve_device("cpu") == torch.device("cpu")
    assert resolve_device("auto").type == ("cuda" if HAS_CUDA else "cpu")


def test_a_bad_device_names_the_option_and_the_choices() -> None:
    with pytest.raises(UserInputError, match="--device 'tpu': use auto, cpu or cuda"):
        resolve_device("tpu")


@pytest.mark.skipif(HAS_CUDA, reason="this machine has a CUDA device, so asking for one is not an error")
def test_cuda_without_a_gpu_is_a_one_line_user_error() -> None:
    with pytest.raises(UserInputError, match="torch sees no CUDA device.*use --device cpu"):
        load_engine(EngineConfig(device="cuda"))


def test_a_cpu_engine_keeps_everything_on_the_cpu() -> None:
    engine = load_engine(EngineConfig(device="cpu"))
    assert engine.device.type == "cpu" and engine.hand.faces.device.type == "cpu"
    assert next(engine.graspnet.parameters()).device.type == "cpu"


@pytest.mark.skipif(not HAS_CUDA, reason="needs a CUDA device (run on the accelerator machine)")
def test_the_pipeline_on_cuda_matches_the_cpu() -> None:
    obj = load_object("mug")
    cpu = GraspEngine.from_pretrained(device="cpu")
    gpu = GraspEngine.from_pretrained(device="cuda")
    assert gpu.hand.faces.device.type == "cpu", "the engine's public hand stays on the CPU"
    a = cpu.synthesize(obj, k=4, seed=3, steps=20)
    b = gpu.synthesize(obj, k=4, seed=3, steps=20)
    np.testing.assert_allclose(b.contact, a.contact, atol=1e-4)
    # 20 Adam steps amplify float differences a little; the hands must still agree to a millimetre
    assert np.abs(b.hand_verts - a.hand_verts).max() < 1e-3
    res = gpu.refine(obj, b.contact, gpu.predict_grasp(obj, b.contact).params, "pap", 3, record=True)
    assert res.trajectory is not None and res.params.transl.device.type == "cpu"
