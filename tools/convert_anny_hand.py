"""Convert the CC0 MakeHuman right hand shipped in the PyPI package ``anny`` into MANO layout.

Developer tool, run once; its output ``assets/hand/default_hand.npz`` is committed. ``anny`` (and
``warp-lang``, which it pulls in) is needed by this tool only, never by c2g at run time, so run it
from a separate venv (torch must be pinned, or pip pulls a multi-GB CUDA build)::

    python3.11 -m venv /work/anny_venv
    /work/anny_venv/bin/pip install torch==2.13.0 anny tqdm
    ANNY_CACHE_DIR=/tmp/anny_cache /work/anny_venv/bin/python tools/convert_anny_hand.py

The first model build takes ~100 s on CPU and writes ~600 MB of cache under ``ANNY_CACHE_DIR``.
Only numpy and trimesh are used for the conversion itself:

1. Build ``anny.Anny(rig="anny-hand.R", topology="hand.R")`` at the neutral phenotype and read
   the rest vertices, the rest bone heads and the 21-bone skinning weights.
2. Merge the bones onto MANO's 16-joint tree (root, wrist and metacarpals -> joint 0; MakeHuman
   finger2/3/5/4/1 = index/middle/pinky/ring/thumb), summing their weights.
3. Move into MANO's right-hand frame: wrist joint at the origin, fingers along -x, thumb side +z,
   palm facing -y; metres.
4. Straighten the relaxed rest pose through LBS: each finger segment is turned (minimal rotation)
   onto one straight direction per finger in the palm plane, the thumb onto MANO-like directions,
   so that theta = 0 is a flat hand as in MANO. The joints follow from the straightened chains.
5. Cap the wrist hole with a centroid fan (one new vertex, weight 1 on joint 0).
6. Fit a dense affine J_regressor (24 nearest vertices per joint), label the parts, pick the
   fingertip vertices, check the mesh with trimesh and write a pickle-free ``.npz``.
"""

from __future__ import annotations

import argparse
import logging
from collections import deque
from pathlib import Path

import numpy as np
import trimesh
from tqdm import tqdm
from tqdm.contrib.logging import logging_redirect_tqdm

LOG = logging.getLogger("convert_anny_hand")
REPO_ROOT = Path(__file__).resolve().parents[1]

PARENTS = np.array([-1, 0, 1, 2, 0, 4, 5, 0, 7, 8, 0, 10, 11, 0, 13, 14], dtype=np.int64)
# MANO finger chains (joint ids) in the order thumb, index, middle, ring, pinky (= part ids 1..5).
CHAINS: dict[str, tuple[int, int, int]] = {
    "thumb": (13, 14, 15),
    "index": (1, 2, 3),
    "middle": (4, 5, 6),
    "ring": (10, 11, 12),
    "pinky": (7, 8, 9),
}
PART_IDS = {"palm": 0, "thumb": 1, "index": 2, "middle": 3, "ring": 4, "pinky": 5}
# MakeHuman bone name -> MANO joint (MakeHuman finger1..5 = thumb, index, middle, ring, little).
# fmt: off
BONE_TO_JOINT: dict[str, int] = {
    "root": 0, "wrist.R": 0,
    "metacarpal1.R": 0, "metacarpal2.R": 0, "metacarpal3.R": 0, "metacarpal4.R": 0,
    "finger2-1.R": 1, "finger2-2.R": 2, "finger2-3.R": 3,     # index
    "finger3-1.R": 4, "finger3-2.R": 5, "finger3-3.R": 6,     # middle
    "finger5-1.R": 7, "finger5-2.R": 8, "finger5-3.R": 9,     # little (pinky)
    "finger4-1.R": 10, "finger4-2.R": 11, "finger4-3.R": 12,  # ring
    "finger1-1.R": 13, "finger1-2.R": 14, "finger1-3.R": 15,  # thumb
}
# fmt: on
# Flat-pose yaw of each long finger in the palm plane (deg, + = radial, toward +z).
FLAT_YAW_DEG = {"index": 4.0, "middle": 0.0, "ring": -4.0, "pinky": -10.0}
# MANO-like flat thumb directions (unit vectors, MANO frame): metacarpal, then both phalanges.
THUMB_DIRS = (np.array([-0.64, 0.03, 0.77]), np.array([-0.82, -0.20, 0.53]))
MID_BAND_M = 1.5e-3  # half-width of the mid-surface band between two finger axes
WEB_SEARCH_M = 0.04  # look for webs no further than this proximal of the MCPs
FINGER_RADIUS_M = 0.02  # a finger vertex lies within this distance of its finger axis
DISTAL_WEIGHT = 0.5  # vertices with more weight than this on a DIP joint define its axis
SOURCE = (
    "MakeHuman/MPFB2 right hand (CC0) via the anny package, converted by tools/convert_anny_hand.py"
)


def load_anny_hand() -> tuple[np.ndarray, np.ndarray, list[str], np.ndarray, np.ndarray]:
    """Build anny's right hand at the neutral phenotype.

    Returns:
        vertices (V, 3) and faces (F, 3) of the open rest mesh (anny body coordinates, metres),
        bone labels (21), rest bone heads (21, 3) and skinning weights (V, 21).
    """
    import anny  # noqa: PLC0415  (developer-only dependency)
    import torch  # noqa: PLC0415

    LOG.info(
        "building anny %s hand model (first run ~100 s; cache in ANNY_CACHE_DIR)", anny.__version__
    )
    model = anny.Anny(rig="anny-hand.R", topology="hand.R")
    with torch.no_grad():
        out = model()
    verts = out["rest_vertices"][0].double().cpu().numpy()
    heads = out["rest_bone_heads"][0].double().cpu().numpy()
    faces = model.get_triangular_faces().cpu().numpy().astype(np.int64)
    labels = list(model.bone_labels)
    idx = model.vertex_bone_indices.cpu().numpy()
    w = model.vertex_bone_weights.double().cpu().numpy()
    weights = np.zeros((len(verts), len(labels)))
    np.add.at(weights, (np.repeat(np.arange(len(verts))[:, None], idx.shape[1], 1), idx), w)
    return verts, faces, labels, heads, weights


def merge_bones(
    labels: list[str], heads: np.ndarray, weights: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Merge MakeHuman bones onto MANO's 16 joints.

    Returns:
        joints (16, 3) at the bone heads and weights (V, 16), summed over merged bones.
    """
    merged = np.zeros((weights.shape[0], 16))
    joints = np.full((16, 3), np.nan)
    for b, name in enumerate(labels):
        j = BONE_TO_JOINT[name]
        merged[:, j] += weights[:, b]
        if name == "wrist.R" or (j > 0 and np.isnan(joints[j, 0])):
            joints[j] = heads[b]
    assert not np.isnan(joints).any()
    merged = np.clip(merged, 0.0, None)
    return joints, merged / merged.sum(1, keepdims=True)


def mano_frame(joints: np.ndarray) -> np.ndarray:
    """Rotation (3, 3) whose rows are MANO's x (distal is -x), y (dorsal), z (radial) axes."""
    mcps = joints[[1, 4, 10, 7]]
    x = -(mcps.mean(0) - joints[0])
    x /= np.linalg.norm(x)
    z = joints[1] - joints[7]  # pinky MCP -> index MCP
    z -= z.dot(x) * x
    z /= np.linalg.norm(z)
    return np.stack([x, np.cross(z, x), z])


def rotation_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Minimal rotation (3, 3) taking direction a onto direction b."""
    a = a / np.linalg.norm(a)
    b = b / np.linalg.norm(b)
    axis = np.cross(a, b)
    s, c = np.linalg.norm(axis), float(a.dot(b))
    if s == 0.0:
        return np.eye(3)  # (anti-parallel directions do not occur here)
    k = axis / s
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    angle = np.arctan2(s, c)
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def distal_axis(
    verts: np.ndarray, weights: np.ndarray, chain: tuple[int, int, int], joints: np.ndarray
) -> np.ndarray:
    """Unit axis of the distal phalanx: principal direction of its vertices, pointing distally."""
    sel = weights[:, chain[2]] > DISTAL_WEIGHT
    pts = verts[sel] - verts[sel].mean(0)
    axis = np.linalg.svd(pts, full_matrices=False)[2][0]
    return axis if axis.dot(joints[chain[2]] - joints[chain[1]]) > 0 else -axis


def straighten(
    verts: np.ndarray, joints: np.ndarray, weights: np.ndarray
) -> tuple[np.ndarray, np.ndarray, dict[str, float]]:
    """Bake the inverse of the rest curl through LBS so that theta = 0 is a flat hand.

    Each finger segment (MCP->PIP, PIP->DIP, DIP->tip) gets the minimal rotation onto one target
    direction: the proximal phalanx's direction with its palmar (y) part removed and its yaw set
    to ``FLAT_YAW_DEG``. The thumb metacarpal and phalanges go onto ``THUMB_DIRS``.

    Returns:
        straightened vertices (V, 3), joints (16, 3), and the rotation (deg) applied per joint.
    """
    R_glob = np.tile(np.eye(3), (16, 1, 1))
    new_joints = joints.copy()
    applied: dict[str, float] = {}
    for name, chain in CHAINS.items():
        a, b, c = chain
        tip_axis = distal_axis(verts, weights, chain, joints)
        segs = [joints[b] - joints[a], joints[c] - joints[b], tip_axis]
        if name == "thumb":
            targets = [THUMB_DIRS[0], THUMB_DIRS[1], THUMB_DIRS[1]]
        else:
            yaw = np.radians(FLAT_YAW_DEG[name])
            u = np.array([-np.cos(yaw), 0.0, np.sin(yaw)])
            targets = [u, u, u]
        for j, seg, tgt in zip(chain, segs, targets):
            R_glob[j] = rotation_between(seg, tgt)
            cos_angle = np.clip((np.trace(R_glob[j]) - 1) / 2, -1, 1)
            applied[f"{name}{j}"] = float(np.degrees(np.arccos(cos_angle)))
        # Joints follow the straightened chain; the first joint of each chain stays.
        new_joints[b] = new_joints[a] + R_glob[a] @ (joints[b] - joints[a])
        new_joints[c] = new_joints[b] + R_glob[b] @ (joints[c] - joints[b])
    # LBS with per-joint rigid maps v -> R_j (v - J_j) + J'_j; joint 0 is the identity.
    per_joint = (
        np.einsum("jab,vjb->vja", R_glob, verts[:, None, :] - joints[None]) + new_joints[None]
    )
    new_verts = np.einsum("vj,vja->va", weights, per_joint)
    return new_verts, new_joints, applied


def cap_wrist(verts: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Close the single boundary loop with a fan around its centroid (one new vertex)."""
    edges = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    key = {tuple(e) for e in edges.tolist()}
    boundary = [e for e in edges.tolist() if (e[1], e[0]) not in key]
    loop_verts = {v for e in boundary for v in e}
    LOG.info("wrist hole: %d boundary edges", len(boundary))
    assert len(boundary) == len(loop_verts), "expected one simple boundary loop"
    centre = len(verts)
    # Each cap face runs its boundary edge backwards, so the winding stays consistent.
    cap = np.array([[b, a, centre] for a, b in boundary], dtype=np.int64)
    ring = np.array(sorted(loop_verts))
    verts = np.vstack([verts, verts[ring].mean(0)])
    return verts, np.vstack([faces, cap])


def fit_regressor(verts: np.ndarray, joints: np.ndarray, k: int = 24) -> np.ndarray:
    """Dense (16, V) regressor: affine weights over the k nearest vertices, closest to uniform."""
    reg = np.zeros((len(joints), len(verts)))
    for j, p in enumerate(joints):
        nn = np.argsort(np.linalg.norm(verts - p, axis=1))[:k]
        A = np.vstack([verts[nn].T, np.ones(k)])  # (4, k)
        b = np.append(p, 1.0)
        w0 = np.full(k, 1.0 / k)
        w = w0 + A.T @ np.linalg.solve(A @ A.T, b - A @ w0)  # min ||w - w0|| s.t. A w = b
        reg[j, nn] = w
    return reg


def vertex_neighbours(faces: np.ndarray, num_verts: int) -> list[np.ndarray]:
    """1-ring neighbour lists."""
    edges = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    edges = np.unique(np.sort(np.concatenate([edges, edges[:, ::-1]]), axis=1), axis=0)
    nbrs: list[list[int]] = [[] for _ in range(num_verts)]
    for a, b in edges.tolist():
        nbrs[a].append(b)
        nbrs[b].append(a)
    return [np.array(n, dtype=np.int64) for n in nbrs]


def components(mask: np.ndarray, nbrs: list[np.ndarray]) -> list[np.ndarray]:
    """Connected components (vertex id arrays, largest first) of the vertices where mask holds."""
    seen = ~mask.copy()
    comps = []
    for s in np.flatnonzero(mask):
        if seen[s]:
            continue
        seen[s] = True
        queue, comp = deque([s]), [s]
        while queue:
            for n in nbrs[queue.popleft()]:
                if not seen[n]:
                    seen[n] = True
                    queue.append(n)
                    comp.append(n)
        comps.append(np.array(comp))
    return sorted(comps, key=len, reverse=True)


def axis_coords(
    verts: np.ndarray, origin: np.ndarray, direction: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Axial and radial coordinates (V,), (V,) of the vertices about a line (origin, direction)."""
    d = direction / np.linalg.norm(direction)
    rel = verts - origin
    axial = rel @ d
    return axial, np.linalg.norm(rel - np.outer(axial, d), axis=1)


def cut_at_webs(verts: np.ndarray, parts: np.ndarray, joints: np.ndarray) -> np.ndarray:
    """Move the finger/palm borders onto the finger webs.

    A web (crotch) is the most distal vertex on the mid-surface between two neighbouring finger
    axes. The thumb keeps only what lies past the thumb-index web along its CMC->IP axis. A
    long finger is what lies past the plane through its web(s), normal to its MCP->DIP axis,
    within ``FINGER_RADIUS_M`` of that axis (the closest axis wins).
    """
    parts = parts.copy()
    order = ["index", "middle", "ring", "pinky"]
    coords = {
        n: axis_coords(verts, joints[CHAINS[n][0]], joints[CHAINS[n][2]] - joints[CHAINS[n][0]])
        for n in order
    }
    not_thumb = parts != PART_IDS["thumb"]
    web: dict[str, list[float]] = {n: [] for n in order}
    for f0, f1 in zip(order[:-1], order[1:]):
        (ax0, rad0), (ax1, rad1) = coords[f0], coords[f1]
        mid = not_thumb & (np.abs(rad0 - rad1) < MID_BAND_M) & (ax0 > -WEB_SEARCH_M)
        depth = 0.5 * (ax0 + ax1)
        crotch = np.flatnonzero(mid)[np.argmax(depth[mid])]
        web[f0].append(float(ax0[crotch]))
        web[f1].append(float(ax1[crotch]))
        LOG.info("web %s/%s at %.1f mm past the MCPs", f0, f1, 1e3 * depth[crotch])

    t_ax, t_rad = axis_coords(verts, joints[13], joints[15] - joints[13])
    mid = np.abs(t_rad - coords["index"][1]) < MID_BAND_M
    crotch = np.flatnonzero(mid)[np.argmax((t_ax + coords["index"][0])[mid])]
    LOG.info("web thumb/index at %.1f mm along the thumb from its CMC", 1e3 * t_ax[crotch])
    parts[(parts == PART_IDS["thumb"]) & (t_ax < t_ax[crotch])] = PART_IDS["palm"]

    not_thumb = parts != PART_IDS["thumb"]
    dist = np.stack([coords[n][1] for n in order], 1)
    beyond = np.stack([coords[n][0] >= np.mean(web[n]) for n in order], 1)
    dist[~beyond] = np.inf
    finger = not_thumb & (dist.min(1) < FINGER_RADIUS_M)
    parts[not_thumb] = PART_IDS["palm"]
    parts[finger] = np.array([PART_IDS[n] for n in order])[dist.argmin(1)[finger]]
    return parts


def clean_labels(parts: np.ndarray, nbrs: list[np.ndarray], max_rounds: int = 10) -> np.ndarray:
    """One majority vote over each 1-ring, then keep the largest connected piece of each part.

    Vertices of smaller pieces take the majority label of their neighbours outside the strays.
    """
    voted = parts.copy()
    for v, n in enumerate(nbrs):
        counts = np.bincount(np.append(parts[n], parts[v]), minlength=6)
        if counts.max() > counts[parts[v]]:
            voted[v] = counts.argmax()
    parts = voted
    for _ in range(max_rounds):
        stray = np.zeros(len(parts), dtype=bool)
        for p in range(6):
            for comp in components(parts == p, nbrs)[1:]:
                stray[comp] = True
        if not stray.any():
            break
        for v in np.flatnonzero(stray):
            good = nbrs[v][~stray[nbrs[v]]]
            if len(good):
                parts[v] = np.bincount(parts[good], minlength=6).argmax()
                stray[v] = False
    return parts


def label_parts(
    verts: np.ndarray, faces: np.ndarray, weights: np.ndarray, joints: np.ndarray
) -> np.ndarray:
    """Per-vertex part ids (0 palm, 1 thumb, 2 index, 3 middle, 4 ring, 5 pinky).

    Merged-weight argmax first (joint 0 -> palm), then the borders are moved onto the finger
    webs (``cut_at_webs``) and the labels cleaned (``clean_labels``).
    """
    joint_part = np.zeros(16, dtype=np.int64)
    for name, chain in CHAINS.items():
        joint_part[list(chain)] = PART_IDS[name]
    nbrs = vertex_neighbours(faces, len(verts))
    parts = cut_at_webs(verts, joint_part[weights.argmax(1)], joints)
    parts = clean_labels(parts, nbrs)
    for p in range(6):
        assert len(components(parts == p, nbrs)) == 1, f"part {p} is not one connected piece"
    return parts.astype(np.int8)


def tip_vertices(
    verts: np.ndarray, parts: np.ndarray, joints: np.ndarray, weights: np.ndarray
) -> np.ndarray:
    """Fingertip vertex per finger (thumb..pinky): distal-most along the distal phalanx axis."""
    tips = []
    for name, chain in CHAINS.items():
        axis = distal_axis(verts, weights, chain, joints)
        cand = np.flatnonzero(parts == PART_IDS[name])
        tips.append(cand[np.argmax((verts[cand] - joints[chain[2]]) @ axis)])
    return np.array(tips, dtype=np.int64)


def check_mesh(verts: np.ndarray, faces: np.ndarray) -> None:
    """Assert watertight, winding-consistent, outward (positive volume), Euler number 2."""
    mesh = trimesh.Trimesh(verts, faces, process=False)
    LOG.info(
        "watertight=%s winding=%s euler=%d volume=%.1f cm^3",
        mesh.is_watertight,
        mesh.is_winding_consistent,
        mesh.euler_number,
        mesh.volume * 1e6,
    )
    assert mesh.is_watertight and mesh.is_winding_consistent
    assert mesh.euler_number == 2, "expected a closed genus-0 surface"  # noqa: PLR2004
    assert mesh.volume > 0


def convert(out_path: Path) -> None:
    """Run the whole conversion and write ``out_path``."""
    steps = tqdm(total=6, desc="convert", unit="step")
    verts, faces, labels, heads, bone_w = load_anny_hand()
    LOG.info("anny hand: %d vertices, %d faces, %d bones", len(verts), len(faces), len(labels))
    steps.update()

    joints, weights = merge_bones(labels, heads, bone_w)
    R = mano_frame(joints)
    verts = (verts - joints[0]) @ R.T
    joints = (joints - joints[0]) @ R.T
    assert joints[13, 1] < 0, "thumb should sit palmar (y < 0)"
    steps.update()

    verts, joints, applied = straighten(verts, joints, weights)
    LOG.info("straightening rotations (deg): %s", {k: round(v, 1) for k, v in applied.items()})
    steps.update()

    verts, faces = cap_wrist(verts, faces)
    weights = np.vstack([weights, np.eye(16)[0]])
    check_mesh(verts, faces)
    steps.update()

    v32 = verts.astype(np.float32)
    reg32 = fit_regressor(verts, joints).astype(np.float32)
    J32 = (reg32.astype(np.float64) @ v32.astype(np.float64)).astype(np.float32)
    LOG.info("regressor joint error %.2e m", np.abs(J32 - joints).max())
    parts = label_parts(verts, faces, weights, joints)
    tips = tip_vertices(verts, parts, joints, weights)
    assert all(parts[t] == i + 1 for i, t in enumerate(tips))
    LOG.info("parts %s, tips %s", np.bincount(parts, minlength=6).tolist(), tips.tolist())
    steps.update()

    data = {
        "v_template": v32,
        "f": faces.astype(np.int64),
        "J_regressor": reg32,
        "J": J32,
        "weights": weights.astype(np.float32),
        "kintree_table": np.stack([PARENTS, np.arange(16, dtype=np.int64)]),
        "shapedirs": np.zeros((len(verts), 3, 10), np.float32),
        "posedirs": np.zeros((len(verts), 3, 135), np.float32),
        "hands_components": np.eye(45, dtype=np.float32),
        "hands_mean": np.zeros(45, np.float32),
        "parts": parts,
        "tip_vertex_ids": tips,
        "side": np.array("right"),
        "units": np.array("m"),
        "source": np.array(SOURCE),
        "licence": np.array("CC0-1.0"),
    }
    w = data["weights"]
    data["weights"] = w / w.sum(1, keepdims=True)
    out_path.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(out_path, **data)
    steps.update()
    steps.close()
    LOG.info(
        "wrote %s (%d vertices, %d faces, %.0f kB)",
        out_path,
        len(verts),
        len(faces),
        out_path.stat().st_size / 1e3,
    )


def main() -> None:
    """Parse the command line and convert."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument(
        "--out",
        type=Path,
        default=REPO_ROOT / "assets/hand/default_hand.npz",
        help="output .npz (default: assets/hand/default_hand.npz)",
    )
    args = parser.parse_args()
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    with logging_redirect_tqdm():
        convert(args.out)


if __name__ == "__main__":
    main()
