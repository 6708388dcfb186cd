"""Procedural everyday objects for the C2G-Synth training set.

Every generator maps a seeded ``numpy.random.Generator`` to one watertight
``trimesh.Trimesh`` in metres. Shapes are built from revolved profiles, convex
hulls (rounded boxes, blades), swept tubes and icospheres, combined with
manifold3d booleans. The nine ObMan/ShapeNet categories are covered, plus six
extra household shapes.

Conventions: the main axis of revolved objects is +z (upright), flat objects
(cellphone, remote, knife) lie in the xy-plane with their length along x.
Meshes are not centred here; ``c2g_core.objects.recipes.build_recipe_mesh`` centres
and validates them.
"""

from __future__ import annotations

import zlib
from collections.abc import Callable

import numpy as np
import trimesh

from c2g_core.objects.shapes import (
    cylinder_z,
    difference,
    orient_outward,
    revolve_profile,
    rounded_box,
    shoulder_arc,
    sweep_tube,
    union,
)

OBMAN_CATEGORIES: tuple[str, ...] = (
    "bottle",
    "bowl",
    "camera",
    "can",
    "cellphone",
    "jar",
    "knife",
    "mug",
    "remote",
)
"""ObMan's nine ShapeNet categories."""

EXTRA_CATEGORIES: tuple[str, ...] = (
    "box",
    "fruit",
    "flashlight",
    "wineglass",
    "hammer",
    "banana",
)
"""Extra procedural household categories beyond ObMan."""

PROCEDURAL_CATEGORIES: tuple[str, ...] = OBMAN_CATEGORIES + EXTRA_CATEGORIES
"""All procedural categories, ObMan's first."""


# ----------------------------------------------------------------------------------------------
# ObMan categories
# ----------------------------------------------------------------------------------------------


def _make_bottle(rng: np.random.Generator) -> trimesh.Trimesh:
    """Bottle: revolved body, curved shoulder, neck and cap; 15–24 cm tall."""
    radius = rng.uniform(0.028, 0.045)
    height = rng.uniform(0.15, 0.24)
    neck_r = rng.uniform(0.011, 0.016)
    cap_h = rng.uniform(0.012, 0.02)
    neck_len = rng.uniform(0.02, 0.045)
    shoulder_z = height * rng.uniform(0.5, 0.68)
    neck_z = height - cap_h - neck_len
    waist = rng.uniform(0.0, 0.15) if rng.random() < 0.4 else 0.0
    body_z = np.linspace(0.006, shoulder_z, 6)
    body_r = radius * (1.0 - waist * np.sin(np.pi * (body_z / shoulder_z)) ** 2)
    profile = [[0.0, 0.0], [radius - 0.005, 0.0]]
    profile += np.stack([body_r, body_z], axis=1).tolist()
    profile += shoulder_arc((radius, shoulder_z), (neck_r, neck_z), 8, rng.uniform(0.7, 1.3))[1:].tolist()
    cap_r = neck_r + rng.uniform(0.001, 0.003)
    profile += [[neck_r, height - cap_h], [cap_r, height - cap_h], [cap_r, height - 0.0015]]
    profile += [[cap_r - 0.0015, height], [0.0, height]]
    return revolve_profile(profile, sections=40)


def _make_bowl(rng: np.random.Generator) -> trimesh.Trimesh:
    """Bowl: thin revolved elliptical shell on a flat foot; Ø12–18 cm."""
    r_out = rng.uniform(0.06, 0.09)
    depth = rng.uniform(0.045, 0.08)
    wall = rng.uniform(0.003, 0.005)
    foot_r = r_out * rng.uniform(0.3, 0.45)
    # Outer surface: ellipse centred at (0, depth) with radii (r_out, depth), cut at the foot.
    phi_foot = -np.arccos(foot_r / r_out)
    z_foot = depth + depth * np.sin(phi_foot)
    phi_out = np.linspace(phi_foot, 0.0, 12)
    outer = np.stack([r_out * np.cos(phi_out), depth + depth * np.sin(phi_out) - z_foot], 1)
    height = depth - z_foot
    r_in = r_out - wall
    depth_in = height - wall * 1.5
    phi_in = np.linspace(0.0, -0.5 * np.pi, 12)
    inner = np.stack([r_in * np.cos(phi_in), height + depth_in * np.sin(phi_in)], axis=1)
    inner[-1, 0] = 0.0
    profile = [[0.0, 0.0]] + outer.tolist() + [[r_out - 0.5 * wall, height + 0.4 * wall]]
    profile += inner.tolist()
    return revolve_profile(profile, sections=48)


def _make_camera(rng: np.random.Generator) -> trimesh.Trimesh:
    """Camera: rounded body, lens barrel, grip and top controls; 10–14 cm wide."""
    w, h, d = rng.uniform(0.10, 0.14), rng.uniform(0.06, 0.085), rng.uniform(0.03, 0.05)
    parts = [rounded_box((w, d, h), rng.uniform(0.005, 0.012), rng.uniform(0.003, 0.008))]
    lens_r = rng.uniform(0.017, min(0.03, 0.42 * h))
    lens_len = rng.uniform(0.015, 0.05)
    lens_x = rng.uniform(-0.12, 0.12) * w
    lens_z = rng.uniform(-0.05, 0.02) * h
    ring_r = lens_r * rng.uniform(1.03, 1.12)
    lens = revolve_profile(
        [
            [0.0, 0.0],
            [lens_r, 0.0],
            [lens_r, lens_len * 0.6],
            [ring_r, lens_len * 0.62],
            [ring_r, lens_len],
            [lens_r * 0.8, lens_len],
            [lens_r * 0.75, lens_len - 0.003],
            [0.0, lens_len - 0.003],
        ],
        sections=32,
    )
    # Barrel axis +z -> -y, starting inside the body.
    lens.apply_transform(trimesh.transformations.rotation_matrix(0.5 * np.pi, [1, 0, 0]))
    lens.apply_translation([lens_x, -0.5 * d + 0.004, lens_z])
    parts.append(lens)
    grip_w = rng.uniform(0.018, 0.03)
    side = rng.choice([-1.0, 1.0])
    grip_x = side * (0.5 * w - 0.5 * grip_w - 0.003)
    if abs(grip_x - lens_x) > lens_r + 0.5 * grip_w + 0.002:
        grip_d = rng.uniform(0.008, 0.016)
        parts.append(
            rounded_box(
                (grip_w, grip_d + 0.006, h * 0.85),
                0.5 * grip_w * 0.9,
                0.006,
                center=(grip_x, -0.5 * d - 0.5 * grip_d + 0.003, -0.05 * h),
            )
        )
    button_x = -side * rng.uniform(0.15, 0.35) * w
    parts.append(cylinder_z(rng.uniform(0.004, 0.007), 0.5 * h - 0.002, 0.5 * h + 0.004, 16, (button_x, 0.0)))
    if rng.random() < 0.6:
        hump_w = rng.uniform(0.02, 0.035)
        parts.append(rounded_box((hump_w, d * 0.7, 0.03), 0.004, 0.004, center=(lens_x, 0.0, 0.5 * h)))
    return union(parts)


def _make_can(rng: np.random.Generator) -> trimesh.Trimesh:
    """Can: revolved cylinder with a domed base, necked top and rim; 8–16 cm tall."""
    radius = rng.uniform(0.026, 0.045)
    height = rng.uniform(0.08, 0.16)
    neck = rng.uniform(0.003, 0.007)
    profile = [
        [0.0, 0.005],
        [radius - 0.006, 0.0],
        [radius - 0.002, 0.0],
        [radius, 0.006],
        [radius, height - 0.012],
        [radius - neck, height - 0.003],
        [radius - neck, height],
        [radius - neck - 0.0025, height],
        [radius - neck - 0.0025, height - 0.004],
        [0.0, height - 0.004],
    ]
    return revolve_profile(profile, sections=48)


def _make_cellphone(rng: np.random.Generator) -> trimesh.Trimesh:
    """Cellphone: thin rounded slab 14–16.5 × 6.8–7.8 × 0.7–0.95 cm, optional camera bump."""
    length, width, thick = rng.uniform(0.14, 0.165), rng.uniform(0.068, 0.078), rng.uniform(0.007, 0.0095)
    body = rounded_box(
        (length, width, thick), rng.uniform(0.006, 0.012), 0.5 * thick * rng.uniform(0.5, 0.95), num_lat=4
    )
    if rng.random() < 0.6:
        bump_l, bump_w = rng.uniform(0.02, 0.04), rng.uniform(0.02, 0.035)
        center = (0.5 * length - 0.5 * bump_l - 0.008, 0.5 * width - 0.5 * bump_w - 0.008, -0.5 * thick)
        bump = rounded_box((bump_l, bump_w, 0.004), 0.006, 0.0015, center=center, num_lat=2)
        body = union([body, bump])
    return body


def _make_jar(rng: np.random.Generator) -> trimesh.Trimesh:
    """Jar: wide revolved body, short shoulder and neck, screw lid; 7–15 cm tall."""
    radius = rng.uniform(0.035, 0.055)
    height = rng.uniform(0.07, 0.15)
    neck_r = radius * rng.uniform(0.72, 0.92)
    lid_h = rng.uniform(0.012, 0.022)
    lid_r = neck_r + rng.uniform(0.002, 0.004)
    neck_z = height - lid_h - rng.uniform(0.004, 0.01)
    shoulder_z = neck_z - rng.uniform(0.006, 0.02)
    profile = [[0.0, 0.0], [radius - 0.006, 0.0], [radius - 0.001, 0.002], [radius, 0.006]]
    profile += shoulder_arc((radius, shoulder_z), (neck_r, neck_z), 6, 0.8).tolist()
    profile += [[neck_r, height - lid_h], [lid_r, height - lid_h], [lid_r, height - 0.002]]
    profile += [[lid_r - 0.002, height], [0.0, height]]
    return revolve_profile(profile, sections=48)


def _make_knife(rng: np.random.Generator) -> trimesh.Trimesh:
    """Knife: wedge blade with a curved belly plus a rounded handle; 18–24 cm long."""
    handle_len = rng.uniform(0.085, 0.12)
    blade_len = rng.uniform(0.09, min(0.15, 0.24 - handle_len))
    blade_w = rng.uniform(0.016, 0.035)
    blade_t = rng.uniform(0.0015, 0.0025)
    tip_y = blade_w * rng.uniform(0.1, 0.45)
    s = np.linspace(0.0, 1.0, 10)
    spine_end = rng.uniform(0.6, 0.85)
    spine_x = np.concatenate([[-0.01], blade_len * spine_end * s[1:]])
    spine = np.stack([spine_x, np.full_like(spine_x, 0.5 * blade_w)], 1)
    drop = np.stack(
        [blade_len * (spine_end + (1 - spine_end) * s), 0.5 * blade_w - (0.5 * blade_w - tip_y) * s**1.5], 1
    )
    belly_x = np.concatenate([[-0.01], blade_len * s[1:]])
    belly_y = -0.5 * blade_w + (tip_y + 0.5 * blade_w) * s ** rng.uniform(2.0, 4.0)
    edge = np.stack([belly_x, belly_y], 1)
    thick_pts = np.vstack([spine, drop])
    blade_pts = np.vstack(
        [
            np.column_stack([thick_pts, np.full(len(thick_pts), 0.5 * blade_t)]),
            np.column_stack([thick_pts, np.full(len(thick_pts), -0.5 * blade_t)]),
            np.column_stack([edge, np.full(len(edge), 0.0003)]),
            np.column_stack([edge, np.full(len(edge), -0.0003)]),
        ]
    )
    blade = orient_outward(trimesh.convex.convex_hull(blade_pts))
    handle_w = rng.uniform(0.018, 0.026)
    handle_t = rng.uniform(0.012, 0.018)
    handle = rounded_box(
        (handle_len, handle_w, handle_t),
        0.5 * handle_w * rng.uniform(0.5, 0.95),
        0.5 * handle_t * rng.uniform(0.6, 0.95),
        center=(-0.5 * handle_len, 0.0, 0.0),
    )
    return union([blade, handle])


def _make_mug(rng: np.random.Generator) -> trimesh.Trimesh:
    """Mug: revolved body with a real cavity and a swept loop handle; Ø7–9 cm, 8–11 cm tall."""
    radius = rng.uniform(0.035, 0.045)
    height = rng.uniform(0.08, 0.11)
    wall = rng.uniform(0.003, 0.006)
    bottom = rng.uniform(0.006, 0.01)
    flare = min(rng.uniform(0.0, 0.006), 0.045 - radius)  # keep the rim at Ø 7–9 cm
    top_r = radius + flare
    body_profile = [[0.0, 0.0], [radius - 0.003, 0.0], [radius, 0.003], [top_r, height], [0.0, height]]
    body = revolve_profile(body_profile, sections=48)
    # Handle: ellipse in the xz-plane, swept circle of radius b, clear gap g to the body.
    b = rng.uniform(0.004, 0.0065)
    gap = rng.uniform(0.012, 0.022)
    a_x = 0.5 * (gap + b + wall) + rng.uniform(0.005, 0.01)
    a_z = min(height * rng.uniform(0.28, 0.38), 0.5 * height - 0.01 - b)
    c_z = 0.5 * height + rng.uniform(-0.03, 0.05) * height
    c_x = radius + 0.5 * flare + gap - a_x + b
    t = np.linspace(0.0, 2.0 * np.pi, 40, endpoint=False)
    loop = np.stack([c_x + a_x * np.cos(t), np.zeros_like(t), c_z + a_z * np.sin(t)], axis=1)
    handle = sweep_tube(loop, np.full(len(t), b), binormal=(0, 1, 0), sections=12, closed=True)
    cavity = revolve_profile(
        [
            [0.0, bottom],
            [radius - wall - 0.003, bottom],
            [radius - wall, bottom + 0.003],
            [top_r - wall, height + 0.01],
            [0.0, height + 0.01],
        ],
        sections=48,
    )
    return difference(union([body, handle]), cavity)


def _make_remote(rng: np.random.Generator) -> trimesh.Trimesh:
    """Remote control: elongated rounded box with a grid of buttons; 14–21 cm long."""
    length, width, thick = rng.uniform(0.14, 0.21), rng.uniform(0.04, 0.055), rng.uniform(0.015, 0.025)
    r_xy = 0.5 * width * rng.uniform(0.3, 0.9)
    r_z = thick * rng.uniform(0.2, 0.4)
    body = rounded_box((length, width, thick), r_xy, r_z, num_lat=4)
    rows, cols = int(rng.integers(3, 6)), int(rng.integers(2, 4))
    btn_r = rng.uniform(0.003, 0.0045)
    xs = np.linspace(-0.25, 0.3, rows) * length
    ys = np.linspace(-1.0, 1.0, cols) * (0.5 * width - r_z - btn_r - 0.004)
    top = 0.5 * thick - 0.0005
    buttons = [cylinder_z(btn_r, top - 0.002, top + 0.0015, 10, (x, y)) for x in xs for y in ys]
    power = cylinder_z(btn_r * 1.3, top - 0.002, top + 0.0015, 14, (0.4 * length, 0.0))
    return union([body, *buttons, power])


# ----------------------------------------------------------------------------------------------
# Extra categories
# ----------------------------------------------------------------------------------------------


def _make_box(rng: np.random.Generator) -> trimesh.Trimesh:
    """Box (carton, tissue or tea box): slightly rounded cuboid; largest side 6–22 cm."""
    largest = rng.uniform(0.06, 0.22)
    mid = largest * rng.uniform(0.35, 1.0)
    small = max(0.025, mid * rng.uniform(0.2, 1.0))
    dims = rng.permutation([largest, mid, small])
    radius = rng.uniform(0.001, 0.006)
    return rounded_box(dims, radius, radius, num_lat=2, num_lon=8)


def _make_fruit(rng: np.random.Generator) -> trimesh.Trimesh:
    """Fruit (apple/orange/lemon-like): bumpy ellipsoid icosphere; Ø6–11 cm."""
    sphere = trimesh.creation.icosphere(subdivisions=3)
    dirs = sphere.vertices / np.linalg.norm(sphere.vertices, axis=1, keepdims=True)
    radius = rng.uniform(0.03, 0.05)
    axes = radius * np.array([1.0, rng.uniform(0.88, 1.12), rng.uniform(0.8, 1.25)])
    freqs = rng.normal(size=(4, 3)) * rng.uniform(1.0, 2.5)
    phases = rng.uniform(0.0, 2.0 * np.pi, size=4)
    amps = rng.uniform(0.0, 0.04, size=4)
    bump = 1.0 + (amps * np.cos(dirs @ freqs.T + phases)).sum(axis=1)
    dimple = rng.uniform(0.0, 0.12) * (np.exp(-((1 - dirs[:, 2]) / 0.05)) + np.exp(-((1 + dirs[:, 2]) / 0.08)))
    verts = dirs * axes * (bump - dimple)[:, None]
    return orient_outward(trimesh.Trimesh(verts, sphere.faces, process=True))


def _make_flashlight(rng: np.random.Generator) -> trimesh.Trimesh:
    """Flashlight: revolved tube handle, tapered head and recessed lens; 12–22 cm long."""
    r_handle = rng.uniform(0.012, 0.018)
    length = rng.uniform(0.12, 0.22)
    r_head = r_handle * rng.uniform(1.15, 1.6)
    head_len = rng.uniform(0.025, 0.05)
    taper = rng.uniform(0.01, 0.025)
    z_head = length - head_len
    profile = [[0.0, 0.0], [r_handle - 0.003, 0.0], [r_handle, 0.003]]
    ridges = int(rng.integers(0, 4))
    for k in range(ridges):
        z = 0.02 + k * 0.012
        profile += [
            [r_handle, z],
            [r_handle + 0.0012, z + 0.002],
            [r_handle + 0.0012, z + 0.006],
            [r_handle, z + 0.008],
        ]
    profile += [[r_handle, z_head - taper], [r_head, z_head], [r_head, length]]
    profile += [[r_head - 0.002, length], [r_head - 0.003, length - 0.003], [0.0, length - 0.003]]
    return revolve_profile(profile, sections=36)


def _make_wineglass(rng: np.random.Generator) -> trimesh.Trimesh:
    """Wine glass: foot, thin stem and hollow elliptical bowl; 13–22 cm tall."""
    foot_r = rng.uniform(0.03, 0.04)
    foot_t = rng.uniform(0.003, 0.005)
    stem_r = rng.uniform(0.0035, 0.005)
    stem_h = rng.uniform(0.045, 0.085)
    bowl_r = rng.uniform(0.035, 0.048)
    bowl_h = rng.uniform(0.04, 0.06)
    rim_frac = rng.uniform(0.3, 0.7)
    wall = rng.uniform(0.002, 0.003)
    base = foot_t + 0.008 + stem_h
    phi_stem = -np.arccos(stem_r / bowl_r)
    z_c = base - bowl_h * np.sin(phi_stem)  # ellipse centre: the stem meets the bowl at base
    phi_rim = np.arcsin(rim_frac)
    phi_o = np.linspace(phi_stem, phi_rim, 14)
    outer = np.stack([bowl_r * np.cos(phi_o), z_c + bowl_h * np.sin(phi_o)], 1)
    z_rim = outer[-1, 1]
    in_r, in_h = bowl_r - wall, bowl_h - 0.004
    phi_top = np.arcsin(min((z_rim - z_c) / in_h, 0.99))
    phi_i = np.linspace(phi_top, -0.5 * np.pi, 14)
    inner = np.stack([in_r * np.cos(phi_i), z_c + in_h * np.sin(phi_i)], 1)
    inner[-1, 0] = 0.0
    profile = [[0.0, 0.0], [foot_r, 0.0], [foot_r, foot_t], [stem_r * 2.2, foot_t + 0.004]]
    profile += [[stem_r, foot_t + 0.008]] + outer.tolist()
    profile += [[0.5 * (outer[-1, 0] + inner[0, 0]), z_rim + 0.0005]] + inner.tolist()
    return revolve_profile(profile, sections=40)


def _make_hammer(rng: np.random.Generator) -> trimesh.Trimesh:
    """Hammer: rounded handle plus a head with a striking face and a tapered peen; ≤ 25 cm."""
    handle_len = rng.uniform(0.16, 0.22)
    hw, ht = rng.uniform(0.022, 0.03), rng.uniform(0.016, 0.022)
    handle = rounded_box((hw, ht, handle_len), 0.5 * ht * 0.9, 0.006, center=(0, 0, 0.5 * handle_len))
    head_len = rng.uniform(0.08, 0.12)
    head_s = rng.uniform(0.02, 0.028)
    z_head = handle_len - 0.25 * head_s
    head = rounded_box((head_len * 0.7, head_s, head_s), 0.002, 0.002, center=(0.05 * head_len, 0, z_head))
    face_r = head_s * rng.uniform(0.5, 0.6)
    face = cylinder_z(face_r, 0.0, 0.3 * head_len, 24)
    face.apply_transform(trimesh.transformations.rotation_matrix(0.5 * np.pi, [0, 1, 0]))
    face.apply_translation([0.3 * head_len, 0, z_head])
    peen_pts = np.array(
        [
            [sx, sy * 0.5 * head_s, sz * 0.5 * head_s * (1.0 if sx < 0 else rng.uniform(0.15, 0.35))]
            for sx in (-0.3 * head_len, -0.5 * head_len)
            for sy in (-1, 1)
            for sz in (-1, 1)
        ]
    )
    peen = orient_outward(trimesh.convex.convex_hull(peen_pts + [0, 0, z_head]))
    return union([handle, head, face, peen])


def _make_banana(rng: np.random.Generator) -> trimesh.Trimesh:
    """Banana: tapered, slightly pentagonal tube swept along an arc; 15–22 cm long."""
    arc_len = rng.uniform(0.15, 0.22)
    bend_r = rng.uniform(0.08, 0.16)
    angle = arc_len / bend_r
    r_max = rng.uniform(0.015, 0.02)
    s = np.linspace(0.0, 1.0, 36)
    ang = (s - 0.5) * angle
    curve = np.stack([bend_r * np.sin(ang), np.zeros_like(s), -bend_r * np.cos(ang)], axis=1)
    radii = r_max * np.clip(np.sin(np.pi * s), 0.0, None) ** 0.55
    radii = np.maximum(radii, 0.2 * r_max)
    stalk = s > 0.9
    radii[stalk] = np.maximum(0.25 * r_max, radii[stalk] * 0.6)
    ridge = rng.uniform(0.02, 0.07)
    return sweep_tube(
        curve, radii, binormal=(0, 1, 0), sections=20, closed=False, ring_scale=lambda th: 1.0 + ridge * np.cos(5 * th)
    )


_GENERATORS: dict[str, Callable[[np.random.Generator], trimesh.Trimesh]] = {
    "bottle": _make_bottle,
    "bowl": _make_bowl,
    "camera": _make_camera,
    "can": _make_can,
    "cellphone": _make_cellphone,
    "jar": _make_jar,
    "knife": _make_knife,
    "mug": _make_mug,
    "remote": _make_remote,
    "box": _make_box,
    "fruit": _make_fruit,
    "flashlight": _make_flashlight,
    "wineglass": _make_wineglass,
    "hammer": _make_hammer,
    "banana": _make_banana,
}
assert tuple(_GENERATORS) == PROCEDURAL_CATEGORIES


def procedural_rng(category: str, seed: int) -> np.random.Generator:
    """Return the generator's random stream for ``(category, seed)``, stable across runs."""
    return np.random.default_rng([zlib.crc32(category.encode("utf-8")), int(seed)])


def generate_procedural(category: str, seed: int) -> trimesh.Trimesh:
    """Generate one procedural object, in metres, not centred.

    Args:
        category: One of ``PROCEDURAL_CATEGORIES``.
        seed: Non-negative integer; the same (category, seed) always gives the same mesh.

    Returns:
        A watertight mesh in the category's canonical pose.

    Raises:
        KeyError: If the category is unknown.
    """
    if category not in _GENERATORS:
        raise KeyError(f"unknown procedural category {category!r}; expected one of {PROCEDURAL_CATEGORIES}")
    return _GENERATORS[category](procedural_rng(category, seed))
