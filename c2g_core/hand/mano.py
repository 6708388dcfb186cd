"""Read MANO-format model files without chumpy or arbitrary code, and build :class:`HandModel` from them.

A MANO v1.2 pickle holds one chumpy expression (``shapedirs``) and a ``scipy.sparse`` ``J_regressor``. The
restricted unpickler below maps exactly those classes to inert placeholders and refuses every other global, so a
pickle can never run code. A converted ``.npz`` (``c2g convert-mano``) loads with ``allow_pickle=False``.
"""

from __future__ import annotations

import io
import pickle
from pathlib import Path

import numpy as np

from c2g_core.assets import DEFAULT_HAND_PATH
from c2g_core.atomic import atomic_open
from c2g_core.errors import HandFileError
from c2g_core.hand.model import REQUIRED_KEYS, HandModel


class UnsafePickleError(pickle.UnpicklingError):
    """Raised when a pickle asks for a class outside the small list a MANO file needs."""


class UnsafeHandFileError(HandFileError, UnsafePickleError):
    """A hand file whose pickle asks for a class a MANO file does not use (nothing in it is run)."""


class _Placeholder:
    """Inert stand-in for a foreign class (chumpy ``Ch``/``Select``, scipy's ``csc_matrix``)."""

    kind = "object"

    def __init__(self, *args: object, **kwargs: object) -> None:
        self.args = args
        self.state: dict = {}

    def __setstate__(self, state: object) -> None:
        if isinstance(state, tuple):  # (state, slotstate) form
            merged: dict = {}
            for part in state:
                if isinstance(part, dict):
                    merged.update(part)
            state = merged
        self.state = dict(state) if isinstance(state, dict) else {"value": state}

    def __reduce__(self):  # never re-pickled
        raise TypeError("placeholders are not picklable")


class _Ch(_Placeholder):
    kind = "chumpy.Ch"


class _Select(_Placeholder):
    kind = "chumpy.Select"


class _Csc(_Placeholder):
    kind = "scipy.csc"


def numpy_reconstruct():
    """numpy's array-unpickling helper ``_reconstruct`` (the one function a restricted unpickler of numpy arrays
    must allow), from wherever this numpy version keeps it."""
    try:
        from numpy._core.multiarray import _reconstruct
    except ImportError:  # numpy < 2
        from numpy.core.multiarray import _reconstruct  # type: ignore[no-redef]
    return _reconstruct


def _allowed_global(module: str, name: str):
    if module in ("numpy.core.multiarray", "numpy._core.multiarray") and name == "_reconstruct":
        return numpy_reconstruct()
    if module == "numpy" and name == "ndarray":
        return np.ndarray
    if module == "numpy" and name == "dtype":
        return np.dtype
    if module in ("__builtin__", "builtins") and name == "set":
        return set
    if module == "_codecs" and name == "encode":
        import _codecs

        return _codecs.encode
    if module == "chumpy.ch" and name == "Ch":
        return _Ch
    if module == "chumpy.reordering" and name == "Select":
        return _Select
    if module.startswith("scipy.sparse") and name == "csc_matrix":
        return _Csc
    return None


class RestrictedUnpickler(pickle.Unpickler):
    """Unpickler that only resolves the globals official MANO files use."""

    def find_class(self, module: str, name: str):  # noqa: D102
        obj = _allowed_global(module, name)
        if obj is None:
            raise UnsafePickleError(
                f"refusing to load global '{module}.{name}': a MANO file only holds numpy arrays, chumpy arrays "
                "and a scipy sparse matrix. This file is not a MANO model, or it was tampered with."
            )
        return obj


def _densify(value: object) -> object:
    """Turn placeholders into numpy arrays."""
    if isinstance(value, _Ch):
        return np.asarray(value.state.get("x", value.state.get("value")))
    if isinstance(value, _Select):
        a = _densify(value.state["a"])
        idxs = np.asarray(value.state["idxs"])
        shape = value.state.get("preferred_shape")
        out = np.ravel(a)[idxs]
        return out.reshape(shape) if shape is not None else out
    if isinstance(value, _Csc):
        st = value.state
        shape = tuple(st.get("_shape", st.get("shape")))
        data, indices, indptr = np.asarray(st["data"]), np.asarray(st["indices"]), np.asarray(st["indptr"])
        dense = np.zeros(shape, dtype=np.float64)
        for col in range(shape[1]):
            lo, hi = indptr[col], indptr[col + 1]
            dense[indices[lo:hi], col] = data[lo:hi]
        return dense
    if isinstance(value, _Placeholder):
        raise UnsafePickleError(f"cannot interpret a pickled {value.kind}")
    return value


def read_mano_pickle(data: bytes | Path | str) -> dict[str, np.ndarray]:
    """Read a MANO pickle (Python 2 or 3 protocol) through the restricted unpickler.

    Raises:
        UnsafePickleError: the pickle references a class outside the allowed list (nothing is executed).
    """
    raw = Path(data).read_bytes() if isinstance(data, (str, Path)) else data
    obj = RestrictedUnpickler(io.BytesIO(raw), encoding="latin1").load()
    if not isinstance(obj, dict):
        raise UnsafePickleError(f"a MANO pickle holds a dict, this one holds {type(obj).__name__}")
    out: dict[str, np.ndarray] = {}
    for key, value in obj.items():
        value = _densify(value)
        out[str(key)] = value if isinstance(value, np.ndarray) else np.asarray(value)
    return out


def read_mano_dict(path: str | Path) -> dict[str, np.ndarray]:
    """Read a MANO-layout model from ``.pkl`` (restricted unpickler) or ``.npz`` (no pickle allowed)."""
    path = Path(path)
    if not path.is_file():
        raise HandFileError(
            f"hand model file '{path}' does not exist. Give the path to MANO_RIGHT.pkl (from mano.is.tue.mpg.de) "
            "or to an .npz written by `c2g convert-mano`."
        )
    try:
        if path.suffix == ".npz":
            with np.load(path, allow_pickle=False) as z:
                data = {k: z[k] for k in z.files}
        else:
            data = read_mano_pickle(path)
    except UnsafePickleError as err:
        raise UnsafeHandFileError(f"not a MANO pickle: {path} ({err}); nothing in it was run") from err
    except Exception as err:  # truncated or junk files raise many kinds of errors
        kind = "npz" if path.suffix == ".npz" else "MANO pickle"
        raise HandFileError(f"not a {kind}: {path} ({type(err).__name__}: {err}). Give MANO_RIGHT.pkl from "
                            "mano.is.tue.mpg.de or an .npz written by `c2g convert-mano`.") from err  # fmt: skip
    missing = [k for k in REQUIRED_KEYS if k not in data]
    if missing:
        raise HandFileError(f"'{path}' is not a MANO-layout model: it lacks {missing}")
    return data


def write_mano_npz(data: dict[str, np.ndarray], out: str | Path) -> Path:
    """Write a MANO-layout dict as a pickle-free ``.npz`` (string entries become numpy unicode arrays)."""
    out = Path(out)
    clean: dict[str, np.ndarray] = {}
    for k, v in data.items():
        arr = np.asarray(v)
        if arr.dtype == object:
            raise ValueError(f"entry '{k}' is not a plain array")
        clean[k] = arr
    with atomic_open(out) as f:
        np.savez_compressed(f, **clean)
    return out


def load_mano(
    path: str | Path, *, flat_hand_mean: bool, use_pca: bool = False, num_pca_comps: int = 45
) -> HandModel:
    """Load a user's ``MANO_RIGHT.pkl`` (chumpy-free) or a converted ``.npz`` as a :class:`HandModel`."""
    data = read_mano_dict(path)
    return HandModel(
        data, flat_hand_mean=flat_hand_mean, use_pca=use_pca, num_pca_comps=num_pca_comps, name=Path(path).stem
    )


def default_hand() -> HandModel:
    """The embedded default hand (CC0 MakeHuman right hand in MANO layout); needs no licensed file."""
    if not DEFAULT_HAND_PATH.is_file():
        raise FileNotFoundError(f"the default hand '{DEFAULT_HAND_PATH}' is missing; reinstall c2g from its repository")
    data = read_mano_dict(DEFAULT_HAND_PATH)
    return HandModel(data, flat_hand_mean=True, name="default")
