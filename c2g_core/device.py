"""Which torch device a command runs on: ``--device auto|cpu|cuda``, resolved once, with a clear error."""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from typing import Literal

import torch

from c2g_core.errors import UserInputError

DeviceSpec = Literal["auto", "cpu", "cuda"]
"""'auto': the first CUDA GPU when torch sees one, else the CPU."""


def resolve_device(spec: str, index: int | None = None) -> torch.device:
    """The device of ``spec`` ('auto', 'cpu', 'cuda' or 'cuda:N'); ``index`` picks the GPU of 'auto'/'cuda'.

    Raises:
        UserInputError: CUDA was asked for and torch sees no CUDA device, or the spec is not a device.
    """
    if spec == "auto":
        spec = "cuda" if torch.cuda.is_available() else "cpu"
    if spec == "cpu":
        return torch.device("cpu")
    if not spec.startswith("cuda"):
        raise UserInputError(f"--device {spec!r}: use auto, cpu or cuda (cuda:N for the N-th GPU)")
    if not torch.cuda.is_available():
        raise UserInputError(
            f"--device {spec}: torch sees no CUDA device (torch {torch.__version__}, "
            f"built for CUDA {torch.version.cuda or 'none'}); install a CUDA build of torch or use --device cpu"
        )
    device = torch.device(spec)
    if device.index is None and index is not None:
        device = torch.device("cuda", index)
    return device


@contextlib.contextmanager
def torch_threads(threads: int | None) -> Iterator[None]:
    """torch with ``threads`` CPU threads inside the block (None: as it is), restored afterwards."""
    before = torch.get_num_threads()
    if threads is not None:
        torch.set_num_threads(threads)
    try:
        yield
    finally:
        torch.set_num_threads(before)
