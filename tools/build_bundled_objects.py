"""Build the bundled objects in ``assets/objects/`` from meshes shipped with pybullet_data.

One-off and deterministic: the same pybullet_data version gives byte-identical files. Run it from
the repository root with the project venv::

    .venv/bin/python tools/build_bundled_objects.py

Each source mesh is read with ``process=False, skip_materials=True`` and its vertices merged
across texture seams (pybullet's OBJ files split them there). Faces that are degenerate or
duplicated are dropped, the mesh is uniformly scaled to metres at a graspable size (5–25 cm
largest extent) and repaired where needed (the mug's open handle tube is capped with triangle
fans and unioned with the body with manifold3d). Files keep the source's axes and origin
(times the scale); ``load_object`` centres them on load. The result must be watertight.
"""

from __future__ import annotations

import argparse
import hashlib
import sys
from pathlib import Path

import numpy as np
import pybullet_data
import trimesh

REPO_ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO_ROOT))

from c2g_core.geometry.repair import clean_mesh, repair_mesh  # noqa: E402

# output name -> (path under pybullet_data, uniform scale to metres, description)
OBJECTS: dict[str, tuple[str, float, str]] = {
    "mug.obj": ("objects/mug.obj", 1.0, "mug; handle rims capped, handle unioned with the body"),
    "duck.obj": ("duck.obj", 0.08, "rubber duck (the visual mesh, not duck_vhacd)"),
    "bunny.obj": ("bunny.obj", 0.07, "Stanford bunny, low-poly"),
    "torus.obj": ("torus/torus_textured.obj", 0.08, "torus (ring)"),
    "sphere.obj": ("sphere_smooth.obj", 0.03, "sphere, 6 cm diameter"),
    "cube.obj": ("toys/cube.obj", 1.0, "toy box; duplicated faces removed"),
    "cylinder.obj": ("toys/cylinder.obj", 1.0, "toy elliptic cylinder"),
    "prism.obj": ("toys/prism.obj", 1.0, "toy prism (a slanted box)"),
}


def build_mesh(source: Path, scale: float) -> trimesh.Trimesh:
    """Read, merge, clean, scale and repair one pybullet_data mesh."""
    raw = trimesh.load(str(source), process=False, skip_materials=True, force="mesh")
    assert isinstance(raw, trimesh.Trimesh)
    mesh = clean_mesh(raw)
    mesh = trimesh.Trimesh(mesh.vertices * scale, mesh.faces, process=False)
    result = repair_mesh(mesh, name=source.name)
    if not result.watertight or "convex hull" in result.steps:
        raise RuntimeError(f"{source}: repair did not give a watertight mesh ({result.steps})")
    return result.mesh


def to_obj_text(mesh: trimesh.Trimesh, header: str) -> str:
    """Write a minimal, deterministic OBJ (vertices in metres with 7 decimals, 1-based faces)."""
    lines = [f"# {line}" for line in header.splitlines()]
    lines += [f"v {x:.7f} {y:.7f} {z:.7f}" for x, y, z in np.asarray(mesh.vertices)]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in np.asarray(mesh.faces)]
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=REPO_ROOT / "assets" / "objects")
    args = parser.parse_args()
    data = Path(pybullet_data.getDataPath())
    args.out.mkdir(parents=True, exist_ok=True)
    for name, (rel, scale, desc) in OBJECTS.items():
        mesh = build_mesh(data / rel, scale)
        header = f"c2g bundled object: {desc}\nsource: pybullet_data/{rel} (zlib licence), scale {scale}, metres"
        text = to_obj_text(mesh, header)
        (args.out / name).write_text(text)
        check = trimesh.load(str(args.out / name), process=False, force="mesh")
        check.merge_vertices()
        assert check.is_watertight, name
        ext = np.ptp(check.vertices, axis=0) * 100
        print(
            f"{name:13s} {len(check.faces):5d} faces  {ext[0]:5.1f} x {ext[1]:5.1f} x {ext[2]:5.1f} cm  "
            f"{check.volume * 1e6:7.1f} cm^3  sha1 {hashlib.sha1(text.encode()).hexdigest()[:10]}"
        )


if __name__ == "__main__":
    main()
