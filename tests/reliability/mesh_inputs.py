"""Hypothesis strategies for hostile mesh files: each draws a ``MeshInput`` (file bytes plus the suffix to save them
under). Built from a few small valid meshes exported by trimesh, then broken in one way per strategy."""

from __future__ import annotations

import functools
from typing import NamedTuple

import numpy as np
import trimesh
from hypothesis import strategies as st

SUPPORTED = ("obj", "ply", "stl", "off", "glb")


class MeshInput(NamedTuple):
    kind: str
    """Which strategy made it (for the tally)."""
    data: bytes
    suffix: str
    """File suffix without the dot ('' for none)."""
    units: str | float = "m"


@functools.cache
def base_meshes() -> tuple[trimesh.Trimesh, ...]:
    """Small valid meshes: closed ones, one with a hole-free annulus, one open bowl."""
    bowl = trimesh.creation.icosphere(1, 0.04)
    bowl = trimesh.Trimesh(bowl.vertices, bowl.faces[bowl.triangles_center[:, 2] < 0.01], process=False)
    return (
        trimesh.creation.box(extents=(0.05, 0.07, 0.09)),
        trimesh.creation.icosphere(1, 0.04),
        trimesh.creation.cylinder(0.03, 0.1, sections=8),
        trimesh.creation.annulus(0.02, 0.04, 0.05, sections=8),
        bowl,
    )


def _export(mesh: trimesh.Trimesh, fmt: str) -> bytes:
    if fmt == "ply_ascii":
        return mesh.export(file_type="ply", encoding="ascii")
    if fmt == "stl_ascii":
        return mesh.export(file_type="stl_ascii").encode()
    out = mesh.export(file_type=fmt)
    return out.encode() if isinstance(out, str) else out


FORMATS = ("obj", "ply", "ply_ascii", "stl", "stl_ascii", "off", "glb")
_SUFFIX = {"ply_ascii": "ply", "stl_ascii": "stl"}


@functools.cache
def valid_export(mesh_index: int, fmt: str) -> bytes:
    return _export(base_meshes()[mesh_index], fmt)


mesh_index = st.integers(0, 4)
fmt = st.sampled_from(FORMATS)
text_fmt = st.sampled_from(("obj", "ply_ascii", "off"))


@st.composite
def empty_files(draw) -> MeshInput:
    data = draw(st.sampled_from([b"", b"\n", b"   \n\t\n", b"# only a comment\n", b"\x00"]))
    return MeshInput("empty", data, draw(st.sampled_from(SUPPORTED)))


@st.composite
def truncated(draw) -> MeshInput:
    f = draw(fmt)
    full = valid_export(draw(mesh_index), f)
    cut = draw(st.integers(0, len(full) - 1))
    return MeshInput("truncated", full[:cut], _SUFFIX.get(f, f))


@st.composite
def non_finite(draw) -> MeshInput:
    mesh = base_meshes()[draw(mesh_index)]
    v = np.array(mesh.vertices, dtype=np.float64)
    bad = draw(st.lists(st.tuples(st.integers(0, len(v) - 1), st.integers(0, 2)), min_size=1, max_size=len(v) * 3))
    value = draw(st.sampled_from([np.nan, np.inf, -np.inf]))
    for i, j in bad:
        v[i, j] = value
    f = draw(st.sampled_from(("obj", "ply", "ply_ascii", "stl", "off")))
    return MeshInput("non_finite", _export(trimesh.Trimesh(v, mesh.faces, process=False), f), _SUFFIX.get(f, f))


@st.composite
def degenerate(draw) -> MeshInput:
    """Zero-area faces: collinear or coincident vertices, repeated indices; sometimes mixed with a few good faces."""
    n = draw(st.integers(3, 12))
    t = np.array(draw(st.lists(st.floats(-1, 1), min_size=n, max_size=n)))
    direction = np.array([1.0, 2.0, 3.0])
    v = t[:, None] * direction  # all on one line
    if draw(st.booleans()):
        v[:] = v[0]  # all coincident
    faces = np.array(draw(st.lists(st.tuples(*[st.integers(0, n - 1)] * 3), min_size=1, max_size=20)))
    mesh = trimesh.Trimesh(v, faces, process=False)
    if draw(st.booleans()):
        good = base_meshes()[draw(mesh_index)]
        mesh = trimesh.util.concatenate([mesh, trimesh.Trimesh(good.vertices, good.faces[: draw(st.integers(1, 4))])])
    f = draw(st.sampled_from(("obj", "ply", "stl", "off")))
    return MeshInput("degenerate", _export(mesh, f), f)


@st.composite
def open_or_non_manifold(draw) -> MeshInput:
    """Faces removed, winding flipped, fins on an edge, duplicated faces, bodies touching at a vertex."""
    mesh = base_meshes()[draw(mesh_index)]
    v, faces = np.array(mesh.vertices), np.array(mesh.faces)
    keep = np.array(draw(st.lists(st.booleans(), min_size=len(faces), max_size=len(faces))))
    if keep.any():
        faces = faces[keep]
    flip = draw(st.lists(st.integers(0, len(faces) - 1), max_size=5))
    faces[flip] = faces[flip][:, ::-1]
    extra_v, extra_f = [], []
    if draw(st.booleans()):  # a fin: a third face on an existing edge
        a, b = faces[0, 0], faces[0, 1]
        extra_v.append(v[a] + np.array([0.0, 0.0, 0.05]))
        extra_f.append([a, b, len(v)])
    if draw(st.booleans()):  # a copy of the first faces (duplicate, maybe reversed)
        dup = faces[: draw(st.integers(1, len(faces)))]
        extra_f.extend((dup[:, ::-1] if draw(st.booleans()) else dup).tolist())
    v = np.concatenate([v, np.array(extra_v).reshape(-1, 3)])
    faces = np.concatenate([faces, np.array(extra_f, dtype=np.int64).reshape(-1, 3)])
    out = trimesh.Trimesh(v, faces, process=False)
    if draw(st.booleans()):  # a second body touching the first at one vertex
        other = base_meshes()[draw(mesh_index)].copy()
        other.apply_translation(out.vertices[0] - other.vertices[0])
        out = trimesh.util.concatenate([out, other])
    f = draw(fmt)
    return MeshInput("open_non_manifold", _export(out, f), _SUFFIX.get(f, f))


@st.composite
def points_and_lines(draw) -> MeshInput:
    n = draw(st.integers(1, 4))
    lines = [f"v {draw(st.floats(-1, 1)):.6f} {draw(st.floats(-1, 1)):.6f} {draw(st.floats(-1, 1)):.6f}"
             for _ in range(n)]  # fmt: skip
    extra = draw(st.sampled_from(["", "f 1 1 1", "l 1 1", "p 1", f"f 1 {min(2, n)} {n}"]))
    data = ("\n".join(lines + [extra]) + "\n").encode()
    if draw(st.booleans()):
        return MeshInput("point", data, "obj")
    ply = (
        f"ply\nformat ascii 1.0\nelement vertex {n}\n"
        + "".join(f"property float {c}\n" for c in "xyz")
        + "end_header\n"
    )
    return MeshInput("point", (ply + "\n".join(" ".join(ln.split()[1:]) for ln in lines) + "\n").encode(), "ply")


@st.composite
def absurd_scale(draw) -> MeshInput:
    mesh = base_meshes()[draw(mesh_index)].copy()
    mesh.apply_scale(draw(st.sampled_from([1e-12, 1e-9, 1e-7, 1e-6, 1e-3, 1e3, 1e6, 1e9, 1e12, 1e30])))
    if draw(st.booleans()):
        mesh.apply_translation(np.array([1.0, -2.0, 3.0]) * draw(st.sampled_from([1e3, 1e6, 1e9])))
    units = draw(st.sampled_from(["m", "cm", "mm", 1e-6, 1e6, 0.0, -1.0, float("nan"), float("inf")]))
    f = draw(fmt)
    return MeshInput("absurd_scale", _export(mesh, f), _SUFFIX.get(f, f), units)


@st.composite
def wrong_extension(draw) -> MeshInput:
    f = draw(fmt)
    own = _SUFFIX.get(f, f)
    suffix = draw(st.sampled_from([s for s in (*SUPPORTED, "exe", "txt", "pt", "pkl", "") if s != own]))
    return MeshInput("wrong_extension", valid_export(draw(mesh_index), f), suffix)


@st.composite
def garbage(draw) -> MeshInput:
    prefix = draw(st.sampled_from([
        b"", b"ply\n", b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n",
        b"ply\nformat ascii 1.0\nelement vertex 99999999999\nend_header\n", b"glTF", b"glTF\x02\x00\x00\x00",
        b"solid x\nfacet normal 0 0 1\n", b"OFF\n", b"OFF\n3 1 0\n", b"v 0 0 0\n", b"\x80" * 80 + b"\xff\xff\xff\xff",
        b"MZ\x90\x00",
    ]))  # fmt: skip
    body = draw(st.binary(max_size=1024))
    return MeshInput("garbage", prefix + body, draw(st.sampled_from(SUPPORTED)))


@st.composite
def bad_indices(draw) -> MeshInput:
    """Faces that index past the vertex list, negative indices, zero (OBJ is 1-based), huge numbers."""
    mesh = base_meshes()[draw(mesh_index)]
    n = len(mesh.vertices)
    bad = st.sampled_from([n, n + 1, 10**6, 2**31, 2**63, -1, -n - 1, -(10**6)])
    faces = np.array(mesh.faces, dtype=object)
    for _ in range(draw(st.integers(1, 5))):
        faces[draw(st.integers(0, len(faces) - 1)), draw(st.integers(0, 2))] = draw(bad)
    if draw(st.booleans()):
        faces = faces[: draw(st.integers(1, 3))]
    vs = "\n".join(f"{a:.6f} {b:.6f} {c:.6f}" for a, b, c in mesh.vertices)
    style = draw(st.sampled_from(["obj", "off", "ply"]))
    if style == "obj":
        one = [[int(i) + 1 if int(i) >= 0 else int(i) for i in f] for f in faces]
        if draw(st.booleans()):
            one[0][0] = 0
        data = "".join(f"v {ln}\n" for ln in vs.splitlines()) + "".join(f"f {a} {b} {c}\n" for a, b, c in one)
    elif style == "off":
        data = f"OFF\n{n} {len(faces)} 0\n{vs}\n" + "".join(f"3 {a} {b} {c}\n" for a, b, c in faces)
    else:
        data = (f"ply\nformat ascii 1.0\nelement vertex {n}\nproperty float x\nproperty float y\nproperty float z\n"
                f"element face {len(faces)}\nproperty list uchar int vertex_indices\nend_header\n{vs}\n"
                + "".join(f"3 {a} {b} {c}\n" for a, b, c in faces))  # fmt: skip
    return MeshInput("bad_indices", data.encode(), style)


_TOKENS = ["0", "1", "-1", "0.5", "1e308", "1e999", "-1e999", "nan", "inf", "-0", "3/", "/", "//", "1/2/3",
           "99999999999999999999", "x", "", "\x00", "é"]  # fmt: skip


@st.composite
def random_text(draw) -> MeshInput:
    """Lines that look like OBJ/OFF/PLY with random tokens."""
    heads = st.sampled_from(["v", "vn", "vt", "f", "o", "g", "usemtl", "mtllib", "s", "#", "3", "OFF", "ply",
                             "element", "property", "end_header", "format"])  # fmt: skip
    line = st.tuples(heads, st.lists(st.sampled_from(_TOKENS), max_size=5)).map(lambda t: " ".join([t[0], *t[1]]))
    lines = draw(st.lists(line, min_size=1, max_size=30))
    return MeshInput("random_text", ("\n".join(lines) + "\n").encode(), draw(st.sampled_from(SUPPORTED)))


STRATEGIES = {
    "empty": empty_files(), "truncated": truncated(), "non_finite": non_finite(), "degenerate": degenerate(),
    "open_non_manifold": open_or_non_manifold(), "point": points_and_lines(), "absurd_scale": absurd_scale(),
    "wrong_extension": wrong_extension(), "garbage": garbage(), "bad_indices": bad_indices(),
    "random_text": random_text(),
}  # fmt: skip
"""name -> strategy; ``bad_mesh_inputs`` draws from all of them."""

bad_mesh_inputs = st.one_of(*STRATEGIES.values())
