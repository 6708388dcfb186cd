"""Seeded synthetic MANO data of the real shapes (no MANO data is ever committed)."""

from __future__ import annotations

import pickle
import sys
import types
from pathlib import Path

import numpy as np

PARENTS_ROOT_U32 = [4294967295, 0, 1, 2, 0, 4, 5, 0, 7, 8, 0, 10, 11, 0, 13, 14]


def make_synthetic_mano(seed: int = 0, num_verts: int = 778) -> dict[str, np.ndarray]:
    """Random MANO v1.2 arrays with the official shapes and dtypes (σ = 3 cm template)."""
    rng = np.random.default_rng(seed)
    import scipy.sparse

    v = rng.normal(0, 0.03, (num_verts, 3))
    f = rng.integers(0, num_verts, (1538, 3)).astype(np.uint32)
    w = rng.random((num_verts, 16)) ** 4
    w /= w.sum(1, keepdims=True)
    jr = np.zeros((16, num_verts))
    for j in range(16):
        jr[j, rng.choice(num_verts, 20, replace=False)] = 1 / 20
    q, _ = np.linalg.qr(rng.normal(size=(45, 45)))
    return {
        "v_template": v,
        "f": f,
        "weights": w,
        "J_regressor": scipy.sparse.csc_matrix(jr),
        "J": jr @ v,
        "shapedirs": rng.normal(0, 1e-3, (num_verts, 3, 10)),
        "posedirs": rng.normal(0, 1e-3, (num_verts, 3, 135)),
        "hands_components": q,
        "hands_mean": rng.normal(0, 0.2, 45),
        "hands_coeffs": rng.normal(0, 1, (1554, 45)),
        "kintree_table": np.array([PARENTS_ROOT_U32, list(range(16))], dtype=np.int64),
        "bs_style": "lbs",
        "bs_type": "lrotmin",
    }


def dense(d: dict) -> dict:
    """The same dict with the sparse regressor densified (what smplx and our loader see)."""
    out = dict(d)
    out["J_regressor"] = np.asarray(d["J_regressor"].todense())
    return out


def write_chumpy_style_pickle(d: dict, path: Path) -> None:
    """Write ``d`` the way the official MANO files are laid out: shapedirs as chumpy Select(Ch), csc regressor
    under ``scipy.sparse.csc``. Fake modules exist only while dumping, so loading needs neither chumpy nor them."""
    ch_mod = types.ModuleType("chumpy.ch")
    re_mod = types.ModuleType("chumpy.reordering")
    csc_mod = types.ModuleType("scipy.sparse.csc")

    class Ch:
        def __init__(self, x):
            self.x = x

        def __reduce__(self):
            return (Ch, (), {"x": self.x})

    class Select:
        def __init__(self, a, idxs, preferred_shape):
            self.a, self.idxs, self.preferred_shape = a, idxs, preferred_shape

        def __reduce__(self):
            return (Select, (), {"a": self.a, "idxs": self.idxs, "preferred_shape": self.preferred_shape})

    class csc_matrix:  # noqa: N801
        def __init__(self, m):
            self.m = m

        def __reduce__(self):
            m = self.m
            return (csc_matrix, (), {"data": m.data, "indices": m.indices, "indptr": m.indptr, "_shape": m.shape,
                                     "maxprint": 50})

    for cls, mod, name in ((Ch, ch_mod, "chumpy.ch"), (Select, re_mod, "chumpy.reordering"),
                           (csc_matrix, csc_mod, "scipy.sparse.csc")):
        cls.__module__ = name
        cls.__qualname__ = cls.__name__
        setattr(mod, cls.__name__, cls)
    saved = {k: sys.modules.get(k) for k in ("chumpy", "chumpy.ch", "chumpy.reordering", "scipy.sparse.csc")}
    sys.modules.update({"chumpy": types.ModuleType("chumpy"), "chumpy.ch": ch_mod, "chumpy.reordering": re_mod,
                        "scipy.sparse.csc": csc_mod})
    try:
        sd = np.asarray(d["shapedirs"])
        payload = dict(d)
        payload["shapedirs"] = Select(Ch(sd.ravel().copy()), np.arange(sd.size), sd.shape)
        payload["J_regressor"] = csc_matrix(d["J_regressor"])
        path.write_bytes(pickle.dumps(payload, protocol=2))
    finally:
        for k, v in saved.items():
            if v is None:
                sys.modules.pop(k, None)
            else:
                sys.modules[k] = v
