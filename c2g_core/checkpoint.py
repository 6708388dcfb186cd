"""Checkpoints: one safetensors file (network, optimiser state, step) plus the resolved config as YAML beside it.

Layout of ``<name>.safetensors``:

* ``model.<state_dict key>``: the network's parameters and buffers (never the hand model's buffers);
* ``optim.<param index>.<state key>``: flattened optimiser state (Adam ``step``, ``exp_avg``, ``exp_avg_sq``);
* ``trainer.step``, ``trainer.epoch``: int64 scalars;
* metadata (str → str): ``format`` (``c2g-checkpoint-1``), ``model_class``, ``step``, ``epoch``, ``dtype``,
  ``config_yaml`` (the same text as the YAML file), ``optim_param_groups`` (JSON, without the tensors) and any extras.

``<name>.yaml`` is the resolved run config (``yaml.safe_dump``) with ``model`` holding the network's config. Both
files are written atomically (temporary file + ``os.replace``); the YAML first, so a checkpoint never lacks it.
Pickle-based files (``.pt``, ``.pth``, ``.ckpt``, ``.pkl``) are refused.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import types
import typing
from collections.abc import Mapping
from pathlib import Path
from typing import Any, NamedTuple

import torch
import yaml
from safetensors import SafetensorError
from safetensors.torch import load_file, save_file
from torch import Tensor

from c2g_core.atomic import write_atomic
from c2g_core.errors import UserInputError

FORMAT = "c2g-checkpoint-1"
SUFFIX = ".safetensors"
PICKLE_SUFFIXES = (".pt", ".pth", ".ckpt", ".pkl", ".pickle", ".bin", ".tar")


class UnsafeCheckpointError(UserInputError):
    """Raised for pickle-based checkpoint files, which c2g never loads."""


class CheckpointNotFoundError(UserInputError, FileNotFoundError):
    """No checkpoint file at the given path."""


class CheckpointFormatError(UserInputError):
    """A file that is not a c2g safetensors checkpoint (another suffix, unreadable, or another format)."""


class HandMismatchError(UserInputError):
    """Weights trained for one hand model loaded with another."""


class NonFiniteCheckpointError(ValueError):
    """Raised instead of writing a checkpoint that contains NaN or inf."""


class Checkpoint(NamedTuple):
    """A loaded checkpoint."""

    model_state: dict[str, Tensor]
    optimizer_state: dict[str, Any] | None
    """A `torch.optim.Optimizer.state_dict()`-shaped dict, or None if the file has no optimiser state."""
    step: int
    epoch: int
    config: dict[str, Any]
    """The resolved config (parsed YAML)."""
    metadata: dict[str, str]


# ---------------------------------------------------------------------- config <-> plain data
def to_plain(obj: Any) -> Any:
    """Turn (nested) dataclasses, tuples and paths into YAML-safe dicts, lists and strings."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: to_plain(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, Mapping):
        return {str(k): to_plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_plain(v) for v in obj]
    if isinstance(obj, Path):
        return str(obj)
    return obj


def config_to_yaml(config: Any) -> str:
    """Serialise a config dataclass (or plain dict) with ``yaml.safe_dump``."""
    return yaml.safe_dump(to_plain(config), sort_keys=False)


def _convert(tp: Any, value: Any) -> Any:
    if value is None:
        return None
    origin = typing.get_origin(tp)
    if origin is typing.Annotated:
        return _convert(typing.get_args(tp)[0], value)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        for a in args:
            if dataclasses.is_dataclass(a) and isinstance(value, Mapping):
                return dataclass_from_dict(a, value)
        if Path in args and isinstance(value, str):
            return Path(value)
        return value
    if dataclasses.is_dataclass(tp) and isinstance(value, Mapping):
        return dataclass_from_dict(tp, value)
    if origin is tuple and isinstance(value, (list, tuple)):
        args = typing.get_args(tp)
        inner = args[0] if args else Any
        return tuple(_convert(inner, v) for v in value)
    if tp is Path and isinstance(value, str):
        return Path(value)
    if tp is float and isinstance(value, int):
        return float(value)
    return value


def dataclass_from_dict(cls: type, data: Mapping[str, Any]) -> Any:
    """Rebuild a (nested, frozen) config dataclass from :func:`to_plain` output; unknown keys are an error."""
    hints = typing.get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - names)
    if unknown:
        raise ValueError(f"{cls.__name__} has no fields {unknown}")
    return cls(**{k: _convert(hints[k], v) for k, v in data.items()})


def _check_suffix(path: Path) -> None:
    if path.suffix.lower() in PICKLE_SUFFIXES:
        raise UnsafeCheckpointError(
            f"'{path}' looks like a pickle-based PyTorch file; c2g never unpickles checkpoints (pickle can run code). "
            "Convert it once, in an environment you trust, to safetensors: python -c \"import torch; "
            "from safetensors.torch import save_file; sd = torch.load('IN.pt', weights_only=True, map_location='cpu'); "
            "save_file({'model.' + k: v.contiguous() for k, v in sd.items()}, 'OUT.safetensors')\" and write the "
            "matching config YAML beside it."
        )
    if path.suffix != SUFFIX:
        raise CheckpointFormatError(f"checkpoints are '{SUFFIX}' files, got '{path}'")


def yaml_path(path: str | Path) -> Path:
    """The config YAML that sits beside a checkpoint."""
    return Path(path).with_suffix(".yaml")


# ---------------------------------------------------------------------- save / load
def save_checkpoint(
    path: str | Path,
    model: torch.nn.Module,
    config: Any,
    optimizer: torch.optim.Optimizer | None = None,
    step: int = 0,
    epoch: int = 0,
    dtype: torch.dtype | None = None,
    metadata: Mapping[str, str] | None = None,
) -> Path:
    """Write a checkpoint (and its YAML) atomically.

    Args:
        path: Target ``.safetensors`` file.
        model: The network (unwrap DDP first); its ``state_dict()`` is saved.
        config: The resolved run config (dataclass or dict); it must hold the network config under ``model``.
        optimizer: Optimiser whose state is saved for an exact resume (None for an exported model).
        step: Optimiser steps done.
        epoch: Epoch the next step belongs to.
        dtype: Cast floating model tensors to this dtype (e.g. ``torch.float16`` for shipping); None keeps them.
        metadata: Extra string metadata.

    Returns:
        The path written.

    Raises:
        NonFiniteCheckpointError: If a model or optimiser tensor holds NaN or inf (nothing is written).
    """
    path = Path(path)
    _check_suffix(path)
    tensors: dict[str, Tensor] = {}
    for k, v in model.state_dict().items():
        t = v.detach().cpu()
        if dtype is not None and t.is_floating_point():
            t = t.to(dtype)
        tensors[f"model.{k}"] = t.contiguous().clone()
    groups_json = ""
    if optimizer is not None:
        sd = optimizer.state_dict()
        for idx, state in sd["state"].items():
            for key, val in state.items():
                tensors[f"optim.{idx}.{key}"] = torch.as_tensor(val).detach().cpu().contiguous().clone()
        groups_json = json.dumps(sd["param_groups"])
    tensors["trainer.step"] = torch.tensor(step, dtype=torch.int64)
    tensors["trainer.epoch"] = torch.tensor(epoch, dtype=torch.int64)
    bad = [k for k, t in tensors.items() if t.is_floating_point() and not bool(torch.isfinite(t).all())]
    if bad:
        raise NonFiniteCheckpointError(f"refusing to write '{path}': non-finite values in {bad[:5]}")
    cfg_yaml = config_to_yaml(config)
    meta = {
        "format": FORMAT,
        "model_class": type(model).__name__,
        "step": str(step),
        "epoch": str(epoch),
        "dtype": str(dtype or "native").replace("torch.", ""),
        "config_yaml": cfg_yaml,
        "optim_param_groups": groups_json,
    }
    hand = getattr(model, "hand", None)
    if hand is not None and hasattr(hand, "v_template"):
        meta["hand"] = hand_identity(hand)
    meta.update({str(k): str(v) for k, v in (metadata or {}).items()})
    write_atomic(yaml_path(path), lambda p: p.write_text(cfg_yaml), fsync=True)
    write_atomic(path, lambda p: save_file(tensors, str(p), metadata=meta), fsync=True)
    return path


def load_checkpoint(path: str | Path, device: torch.device | str = "cpu") -> Checkpoint:
    """Read a checkpoint written by :func:`save_checkpoint` (the config comes from the file's own metadata).

    Raises:
        UnsafeCheckpointError: For pickle-based files.
        CheckpointNotFoundError: If there is no file at ``path``.
        CheckpointFormatError: If the file is not a c2g safetensors checkpoint.

    All three are :class:`UserInputError`, so a command line shows them as one line naming the file.
    """
    path = Path(path)
    _check_suffix(path)
    if not path.is_file():
        raise CheckpointNotFoundError(
            f"no checkpoint at '{path}': the shipped weights are in assets/checkpoints/, a training run's in its "
            "--out folder (model.safetensors, step_*.safetensors)"
        )
    try:
        from safetensors import safe_open

        with safe_open(str(path), framework="pt", device="cpu") as f:
            meta = dict(f.metadata() or {})
        tensors = load_file(str(path), device=str(device))
    except (SafetensorError, OSError) as e:
        raise CheckpointFormatError(
            f"'{path}' is not a readable safetensors file ({e}): the file is damaged or cut short; copy it again or "
            "rewrite it with the run that made it"
        ) from e
    if meta.get("format") != FORMAT:
        raise CheckpointFormatError(
            f"'{path}' is not a c2g checkpoint (format {meta.get('format')!r}, expected {FORMAT!r}): c2g reads the "
            "files `c2g train` writes"
        )
    model_state = {k[len("model."):]: v for k, v in tensors.items() if k.startswith("model.")}
    optim_state = None
    if meta.get("optim_param_groups"):
        state: dict[int, dict[str, Tensor]] = {}
        for k, v in tensors.items():
            if k.startswith("optim."):
                _, idx, key = k.split(".", 2)
                state.setdefault(int(idx), {})[key] = v
        groups = json.loads(meta["optim_param_groups"])
        for g in groups:
            if isinstance(g.get("betas"), list):
                g["betas"] = tuple(g["betas"])
        optim_state = {"state": state, "param_groups": groups}
    config = yaml.safe_load(meta.get("config_yaml", "")) or {}
    return Checkpoint(
        model_state=model_state,
        optimizer_state=optim_state,
        step=int(tensors["trainer.step"]),
        epoch=int(tensors["trainer.epoch"]),
        config=config,
        metadata=meta,
    )


def list_checkpoints(directory: str | Path) -> list[Path]:
    """The ``step_*.safetensors`` checkpoints of a run folder, oldest first."""
    d = Path(directory)
    return sorted(d.glob(f"step_*{SUFFIX}")) if d.is_dir() else []


def latest_checkpoint(directory: str | Path) -> Path | None:
    """The newest ``step_*.safetensors`` in ``directory``, or None."""
    found = list_checkpoints(directory)
    return found[-1] if found else None


def checkpoint_name(step: int) -> str:
    """File name of the checkpoint after ``step`` optimiser steps."""
    return f"step_{step:08d}{SUFFIX}"


def build_model(model_class: str, model_config: Mapping[str, Any], hand: Any = None) -> torch.nn.Module:
    """Construct an untrained network from its class name and plain config dict."""
    from c2g_core import networks as nets

    classes = {
        "ContactCVAE": (nets.ContactCVAE, nets.ContactCVAEConfig, False),
        "GraspNet": (nets.GraspNet, nets.GraspNetConfig, True),
        "Param2Mesh": (nets.Param2Mesh, nets.Param2MeshConfig, True),
    }
    if model_class not in classes:
        raise ValueError(f"unknown model class {model_class!r}; expected one of {sorted(classes)}")
    cls, cfg_cls, needs_hand = classes[model_class]
    cfg = dataclass_from_dict(cfg_cls, model_config)
    if needs_hand:
        if hand is None:
            from c2g_core.hand import default_hand

            hand = default_hand()
        return cls(cfg, hand)
    return cls(cfg)


def hand_identity(hand: Any) -> str:
    """A hand model's identity as a checkpoint records it: its vertex count and a hash of its rest mesh and faces."""
    h = hashlib.sha1()
    h.update(hand.v_template.detach().cpu().double().numpy().tobytes())
    h.update(hand.faces.detach().cpu().numpy().astype("int64").tobytes())
    return f"{hand.num_verts} vertices, sha1 {h.hexdigest()[:12]}"


def check_hand(path: Path, recorded: str | None, hand: Any) -> None:
    """Refuse weights trained for another hand than ``hand`` (checkpoints without a record are the default hand's)."""
    from c2g_core.hand.mano import default_hand  # noqa: PLC0415  (the hand layer sits above checkpoints)

    wanted = recorded if recorded is not None else hand_identity(default_hand())
    given = hand_identity(hand if hand is not None else default_hand())
    if wanted != given:
        raise HandMismatchError(
            f"{path} was trained for the hand with {wanted}, but the given hand has {given}: train weights for this "
            "hand (c2g train grasp --hand FILE) or leave --hand out to use the default hand")


def load_model(path: str | Path, hand: Any = None, device: torch.device | str = "cpu") -> torch.nn.Module:
    """Load a network from a checkpoint, in eval mode, float32, on ``device``.

    Args:
        path: A ``.safetensors`` checkpoint (training or exported, fp16 or fp32).
        hand: The :class:`HandModel` for GraspNet / Param2Mesh (default hand if None); ignored for ContactCVAE.
        device: Target device.

    Returns:
        The network (``ContactCVAE``, ``GraspNet`` or ``Param2Mesh``).
    """
    ckpt = load_checkpoint(path)
    if ckpt.metadata["model_class"] in ("GraspNet", "Param2Mesh"):
        check_hand(Path(path), ckpt.metadata.get("hand"), hand)
    model = build_model(ckpt.metadata["model_class"], ckpt.config.get("model", {}), hand)
    load_weights_into(model, ckpt)
    return model.to(device).eval()


def load_weights_into(model: torch.nn.Module, ckpt: Checkpoint) -> None:
    """Load a checkpoint's network state into ``model`` as float32 (exported files may hold fp16)."""
    model.load_state_dict({k: v.float() if v.is_floating_point() else v for k, v in ckpt.model_state.items()})
