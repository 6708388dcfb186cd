"""End-to-end tests of the ObMan and ContactPose readers on tiny fixtures in the exact on-disk formats.

"MANO" here is the embedded default hand's arrays written as a MANO-format npz, with a random orthonormal PCA basis,
a non-zero ``hands_mean`` and non-zero shape blend shapes so that every convention is exercised.
"""

from __future__ import annotations

import json
import os
import pickle
from pathlib import Path

import numpy as np
import pytest
import torch
import trimesh
from scipy.spatial.transform import Rotation

from c2g_core.data.formats import DatasetFormatError, DatasetNotFoundError, HandFitError, fit_rigid
from c2g_core.data.readers.contactpose import (
    ContactPoseDataset,
    fit_sigmoid,
    list_contactpose_grasps,
    read_contactpose_sample,
)
from c2g_core.data.readers.obman import (
    OBMAN_CAM_EXTR,
    ObManDataset,
    UnsafeDatasetPickleError,
    read_data_pickle,
    read_obman_sample,
)
from c2g_core.geometry.contact import compute_contact_map
from c2g_core.hand import load_mano, read_mano_dict, write_mano_npz
from c2g_core.hand.mano import DEFAULT_HAND_PATH, UnsafePickleError
from c2g_core.structs import GraspSample

CLASS_ID, SAMPLE_ID = "02876657", "fakecyl0001"
OBJ_SCALE = 0.15


# ---------------------------------------------------------------------------------------------- "MANO" fixture
@pytest.fixture(scope="module")
def mano_npz(tmp_path_factory) -> Path:
    rng = np.random.default_rng(0)
    data = read_mano_dict(DEFAULT_HAND_PATH)
    nv = data["v_template"].shape[0]
    data["hands_components"] = np.linalg.qr(rng.normal(size=(45, 45)))[0].astype(np.float32)
    data["hands_mean"] = rng.normal(0, 0.2, 45).astype(np.float32)
    data["shapedirs"] = rng.normal(0, 3e-3, (nv, 3, 10)).astype(np.float32)
    return write_mano_npz(data, tmp_path_factory.mktemp("mano") / "MANO_RIGHT.npz")


@pytest.fixture(scope="module")
def mano_flat(mano_npz):
    return load_mano(mano_npz, flat_hand_mean=True)


@pytest.fixture(scope="module")
def mano_mean(mano_npz):
    return load_mano(mano_npz, flat_hand_mean=False)


def _pose_abs(hand, global_orient, theta_abs, transl=None, betas=None) -> np.ndarray:
    """Pose with an absolute articulation, whatever the model's flat_hand_mean."""
    f = lambda x: torch.as_tensor(np.asarray(x, dtype=np.float32))[None]  # noqa: E731
    out = hand(f(global_orient), hand.hand_pose_from_full(f(theta_abs)), betas=None if betas is None else f(betas),
               transl=None if transl is None else f(transl))  # fmt: skip
    return out.vertices[0].double().numpy()


# ---------------------------------------------------------------------------------------------- ObMan fixture
def _shapenet_cylinder(shapenet_root: Path) -> trimesh.Trimesh:
    """A cylinder normalised to bounding-box diagonal 1 (ShapeNetCore.v2 convention), slightly off-centre."""
    mesh = trimesh.creation.cylinder(radius=0.2, height=0.6, sections=32)
    mesh.apply_scale(1.0 / np.linalg.norm(mesh.extents))
    mesh.apply_translation([0.01, -0.02, 0.03])
    out = shapenet_root / CLASS_ID / SAMPLE_ID / "models" / "model_normalized.obj"
    out.parent.mkdir(parents=True, exist_ok=True)
    mesh.export(out, file_type="obj")
    return mesh


def _obman_scene(mesh: trimesh.Trimesh, hand, theta_abs: np.ndarray):
    """Object affine and a hand (known R_h, T_h) whose index tip is 2 mm off the cylinder side, world frame."""
    r_obj = Rotation.from_rotvec([0.3, -0.8, 0.5]).as_matrix()
    t_obj = np.array([0.05, -0.1, 0.7])
    affine = np.eye(4)
    affine[:3, :3] = OBJ_SCALE * r_obj
    affine[:3, 3] = t_obj
    r_h = Rotation.from_rotvec([1.1, 0.4, -0.7]).as_matrix()
    go = Rotation.from_matrix(r_h).as_rotvec()
    v0 = _pose_abs(hand, go, theta_abs)
    tip = v0[int(hand.tip_ids[1])]
    centre = mesh.bounds.mean(0)
    radius = 0.5 * mesh.extents[0]
    side = OBJ_SCALE * r_obj @ (centre + [radius, 0, 0]) + t_obj
    target = side + 0.002 * r_obj[:, 0]
    t_h = target - tip
    verts_world = v0 + t_h
    return affine, r_obj, t_obj, r_h, verts_world


def _meta_dict(verts_world: np.ndarray, pca: np.ndarray, theta: np.ndarray, affine: np.ndarray) -> dict:
    rng = np.random.default_rng(1)
    return {
        "verts_3d": verts_world.astype(np.float32),
        "coords_3d": verts_world[:21].astype(np.float32),
        "coords_2d": rng.uniform(0, 256, (21, 2)).astype(np.float32),
        "hand_pose": theta.astype(np.float32),
        "pca_pose": pca.astype(np.float32),
        "trans": np.zeros(3, np.float32),
        "pose": np.zeros(156, np.float32),
        "shape": np.zeros(10, np.float32),
        "z": 0.4,
        "side": "right",
        "class_id": CLASS_ID,
        "sample_id": SAMPLE_ID,
        "obj_path": f"/sequoia/data2/dataset/shapenet/ShapeNetCore.v2/{CLASS_ID}/{SAMPLE_ID}/models/"
        "model_normalized.pkl",
        "obj_scale": np.float64(OBJ_SCALE),
        "affine_transform": affine.astype(np.float32),
        "grasp_quality": 0.1,
        "grasp_epsilon": 0.05,
        "grasp_volume": 3.2,
        "obj_texture": "/sequoia/textures/t.jpg",
        "bg_path": "/sequoia/bg/1.jpg",
        "body_tex": "/sequoia/body/1.jpg",
        "sh_coeffs": rng.normal(size=9).astype(np.float32),
        "obj_visibility_ratio": 0.8,
        "depth_min": 0.3, "depth_max": 1.2, "hand_depth_min": 0.3, "hand_depth_max": 0.5,
        "obj_depth_min": 0.35, "obj_depth_max": 0.6,
    }  # fmt: skip


@pytest.fixture(scope="module")
def obman(tmp_path_factory, mano_flat):
    """ObMan root + ShapeNet root with two meta pickles (protocols 2 and 4) and the ground truth."""
    base = tmp_path_factory.mktemp("obman_fixture")
    root, shapenet = base / "obman", base / "ShapeNetCore.v2"
    mesh = _shapenet_cylinder(shapenet)
    rng = np.random.default_rng(2)
    pca = rng.normal(0, 0.4, 45)
    theta = pca @ mano_flat.hands_components.double().numpy()  # flat-mean articulation
    affine, r_obj, t_obj, r_h, verts_world = _obman_scene(mesh, mano_flat, theta)
    meta = _meta_dict(verts_world, pca, theta, affine)
    meta_dir = root / "train" / "meta"
    meta_dir.mkdir(parents=True)
    for i, proto in enumerate((2, 4)):
        (meta_dir / f"{i:08d}.pkl").write_bytes(pickle.dumps(meta, protocol=proto))
    return {"root": root, "shapenet": shapenet, "mesh": mesh, "meta": meta, "theta": theta, "r_obj": r_obj,
            "t_obj": t_obj, "r_h": r_h, "verts_world": verts_world}  # fmt: skip


def _expected_object_frame(fx):
    """Ground truth in the object frame: ShapeNet axes scaled by obj_scale, origin at the bbox centre."""
    obj = fx["mesh"].vertices * OBJ_SCALE + fx["r_obj"].T @ fx["t_obj"]
    centre = 0.5 * (obj.min(0) + obj.max(0))
    return obj - centre, fx["verts_world"] @ fx["r_obj"] - centre


def test_obman_refit_recovers_the_hand_in_the_object_frame(obman, mano_flat) -> None:
    ds = ObManDataset(obman["root"], obman["shapenet"], mano_flat, split="train", num_points=512)
    assert len(ds) == 2
    rec = ds.read(0)
    s = rec.sample
    assert isinstance(s, GraspSample)
    assert rec.mesh_path.name == "model_normalized.obj"  # /sequoia/... .pkl rewritten, .obj used
    assert rec.mesh_path.is_relative_to(obman["shapenet"])
    assert rec.convention == "pca" and rec.fit_residual < 1e-5
    assert s.points.shape == (512, 3) and s.normals.shape == (512, 3) and s.contact.shape == (512,)
    assert s.hand_verts.shape == (mano_flat.num_verts, 3)
    assert all(a.dtype == np.float32 for a in s)

    obj, hand_expected = _expected_object_frame(obman)
    np.testing.assert_allclose(s.hand_verts, hand_expected, atol=2e-5)
    # the points lie on the object (a cylinder about z of radius OBJ_SCALE * r) and fill its box
    radius = OBJ_SCALE * 0.5 * obman["mesh"].extents[0]
    radial = np.linalg.norm(s.points[:, :2], axis=1)
    assert radial.max() <= radius + 1e-5
    np.testing.assert_allclose(np.ptp(s.points, 0), np.ptp(obj, 0), atol=0.01)
    assert np.abs(0.5 * (obj.min(0) + obj.max(0))).max() < 1e-9
    # recovered parameters reproduce the hand; the rotation is the object-frame one
    np.testing.assert_allclose(Rotation.from_rotvec(s.global_orient).as_matrix(), obman["r_obj"].T @ obman["r_h"],
                               atol=1e-5)  # fmt: skip
    np.testing.assert_allclose(s.hand_pose, obman["theta"], atol=1e-6)
    np.testing.assert_allclose(_pose_abs(mano_flat, s.global_orient, s.hand_pose, s.transl), s.hand_verts, atol=5e-5)
    # GT contact is the paper definition at the sampled points; the index tip touches the side
    expected = compute_contact_map(torch.from_numpy(s.points)[None], torch.from_numpy(s.hand_verts)[None])[0]
    np.testing.assert_allclose(s.contact, expected.numpy(), atol=1e-6)
    assert 0.0 <= s.contact.min() and s.contact.max() <= 1.0 and s.contact.max() > 0.5
    # protocol 4 pickle gives the same sample; the same seed gives the same points
    s2 = ds[1]
    for a, b in zip(s, s2):
        np.testing.assert_array_equal(a, b)


def test_obman_camera_frame(obman, mano_flat) -> None:
    meta_path = obman["root"] / "train" / "meta" / "00000000.pkl"
    s = read_obman_sample(meta_path, obman["shapenet"], mano_flat, num_points=256, frame="camera").sample
    obj_world = obman["mesh"].vertices @ (OBJ_SCALE * obman["r_obj"]).T + obman["t_obj"]
    obj_cam = obj_world @ OBMAN_CAM_EXTR.T
    centre = 0.5 * (obj_cam.min(0) + obj_cam.max(0))
    np.testing.assert_allclose(s.hand_verts, obman["verts_world"] @ OBMAN_CAM_EXTR.T - centre, atol=2e-5)
    np.testing.assert_allclose(_pose_abs(mano_flat, s.global_orient, s.hand_pose, s.transl), s.hand_verts, atol=5e-5)


def test_obman_retries_with_hands_mean(tmp_path, obman, mano_mean) -> None:
    """Vertices made with hands_mean added are fitted by the '+mean' convention."""
    pca = np.random.default_rng(3).normal(0, 0.4, 45)
    theta = pca @ mano_mean.hands_components.double().numpy() + mano_mean.hands_mean.double().numpy()
    affine, _, _, _, verts_world = _obman_scene(obman["mesh"], mano_mean, theta)
    meta = _meta_dict(verts_world, pca, theta - mano_mean.hands_mean.double().numpy(), affine)
    path = tmp_path / "00000000.pkl"
    path.write_bytes(pickle.dumps(meta, protocol=2))
    rec = read_obman_sample(path, obman["shapenet"], mano_mean, num_points=64)
    assert rec.convention == "pca+mean" and rec.fit_residual < 1e-5
    np.testing.assert_allclose(rec.sample.hand_pose, theta, atol=1e-5)


def test_obman_large_residual_fails_loudly(tmp_path, obman, mano_flat) -> None:
    meta = dict(obman["meta"])
    noise = np.random.default_rng(4).normal(0, 0.005, meta["verts_3d"].shape)
    meta["verts_3d"] = (meta["verts_3d"] + noise).astype(np.float32)
    path = tmp_path / "00000007.pkl"
    path.write_bytes(pickle.dumps(meta))
    with pytest.raises(HandFitError, match=r"00000007\.pkl.*residual.*mm"):
        read_obman_sample(path, obman["shapenet"], mano_flat, num_points=64)


def test_obman_malformed_files(tmp_path, obman, mano_flat) -> None:
    good = obman["meta"]
    cases = {
        "missing_key": {k: v for k, v in good.items() if k != "verts_3d"},
        "bad_shape": {**good, "affine_transform": np.eye(3)},
        "bad_scale": {**good, "obj_scale": -1.0},
    }
    for name, meta in cases.items():
        path = tmp_path / f"{name}.pkl"
        path.write_bytes(pickle.dumps(meta))
        with pytest.raises(DatasetFormatError, match=name):
            read_obman_sample(path, obman["shapenet"], mano_flat, num_points=16)
    truncated = tmp_path / "truncated.pkl"
    truncated.write_bytes(pickle.dumps(good)[:200])
    with pytest.raises(DatasetFormatError, match="truncated.pkl"):
        read_obman_sample(truncated, obman["shapenet"], mano_flat)
    not_dict = tmp_path / "list.pkl"
    not_dict.write_bytes(pickle.dumps([1, 2]))
    with pytest.raises(DatasetFormatError, match="list.pkl.*dict"):
        read_obman_sample(not_dict, obman["shapenet"], mano_flat)
    wrong_hand = tmp_path / "wrong_hand.pkl"
    wrong_hand.write_bytes(pickle.dumps({**good, "verts_3d": np.zeros((778, 3), np.float32)}))
    with pytest.raises(DatasetFormatError, match="wrong_hand.pkl.*778"):
        read_obman_sample(wrong_hand, obman["shapenet"], mano_flat)
    no_model = tmp_path / "no_model.pkl"
    no_model.write_bytes(pickle.dumps({**good, "sample_id": "missing", "obj_path": None}))
    with pytest.raises(DatasetNotFoundError, match="no_model.pkl.*missing"):
        read_obman_sample(no_model, obman["shapenet"], mano_flat)
    with pytest.raises(DatasetNotFoundError, match="meta"):
        ObManDataset(tmp_path / "nowhere", obman["shapenet"], mano_flat)


class _Evil:
    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self):
        return (os.system, (f"touch {self.marker}",))


def test_obman_malicious_pickle_is_refused(tmp_path, obman, mano_flat) -> None:
    root = tmp_path / "obman"
    meta_dir = root / "train" / "meta"
    meta_dir.mkdir(parents=True)
    marker = tmp_path / "pwned"
    (meta_dir / "00000000.pkl").write_bytes(pickle.dumps({**obman["meta"], "z": _Evil(marker)}))
    ds = ObManDataset(root, obman["shapenet"], mano_flat)
    with pytest.raises(UnsafeDatasetPickleError, match=r"00000000\.pkl.*refusing.*system") as info:
        ds[0]
    assert isinstance(info.value, DatasetFormatError) and isinstance(info.value, UnsafePickleError)
    assert not marker.exists()
    # numpy arrays, numpy scalars and builtin containers are allowed, under every protocol
    payload = {"a": np.arange(6, dtype=np.float32).reshape(2, 3), "b": np.float64(2.5), "c": [1, "x", (2.0,)]}
    for proto in range(0, pickle.HIGHEST_PROTOCOL + 1):
        path = tmp_path / f"ok{proto}.pkl"
        path.write_bytes(pickle.dumps(payload, protocol=proto))
        out = read_data_pickle(path)
        np.testing.assert_array_equal(out["a"], payload["a"])
        assert out["b"] == 2.5 and out["c"] == [1, "x", (2.0,)]


def test_fit_rigid_recovers_a_known_transform() -> None:
    rng = np.random.default_rng(5)
    src = rng.normal(size=(50, 3))
    rot = Rotation.from_rotvec([0.2, 2.5, -1.0]).as_matrix()
    fit = fit_rigid(src, src @ rot.T + [1.0, -2.0, 0.5])
    np.testing.assert_allclose(fit.R, rot, atol=1e-12)
    np.testing.assert_allclose(fit.t, [1.0, -2.0, 0.5], atol=1e-12)
    assert fit.residual < 1e-12


# ---------------------------------------------------------------------------------------------- ContactPose
def test_fit_sigmoid_maps_min_max_and_keeps_zeros() -> None:
    raw = np.array([0.0, 0.2, 0.5, 0.0, 0.9, 0.3])
    out = fit_sigmoid(raw)
    np.testing.assert_allclose(out[[1, 4]], [0.05, 0.95], atol=1e-6)
    assert out[0] == 0 and out[3] == 0
    assert np.all(np.diff(out[[1, 5, 2, 4]]) > 0)
    with pytest.raises(ValueError, match="no observed"):
        fit_sigmoid(np.zeros(4))


def _pose_dict(rotvec, t) -> dict:
    x, y, z, w = Rotation.from_rotvec(rotvec).as_quat()
    return {"translation": list(map(float, t)), "rotation": [float(w), float(x), float(y), float(z)]}


def _matrix(pose: dict) -> np.ndarray:
    out = np.eye(4)
    w, x, y, z = pose["rotation"]
    out[:3, :3] = Rotation.from_quat([x, y, z, w]).as_matrix()
    out[:3, 3] = pose["translation"]
    return out


def _write_grasp(folder: Path, obj: str, *, valid=(False, True), moving=False, betas=None, rng=None) -> dict:
    """One ContactPose grasp folder: annotations.json, mano_fits_15.json, {obj}.ply with thermal colours."""
    rng = rng or np.random.default_rng(0)
    folder.mkdir(parents=True)
    hto = _pose_dict(rng.normal(0, 0.5, 3), rng.normal(0, 0.05, 3))
    joints = rng.normal(0, 0.05, (21, 3)).tolist()
    ann = {
        "frames": [{"hTo": [hto, hto], "oTw": _pose_dict([0, 0, 0], [0, 0, 0]), "object_pose_optimized": True}] * 2,
        "cameras": {"kinect2_left": {"valid": True, "K": {"fx": 600, "fy": 600, "cx": 320, "cy": 240},
                                     "wTc": _pose_dict([0.1, 0, 0], [0, 0, 1])}},
        "hands": [{"valid": valid[0], "moving": moving, "joints": joints},
                  {"valid": valid[1], "moving": moving, "joints": joints}],
    }  # fmt: skip
    (folder / "annotations.json").write_text(json.dumps(ann))
    pose = np.concatenate([rng.normal(0, 0.6, 3), rng.normal(0, 0.8, 15)])
    betas = np.zeros(10) if betas is None else betas
    mtc = _pose_dict(rng.normal(0, 0.5, 3), [0.01, -0.02, 0.05])
    fits = [{"valid": False, "pose": [0.0] * 18, "betas": [0.0] * 10, "mTc": mtc},
            {"valid": True, "pose": pose.tolist(), "betas": betas.tolist(), "mTc": mtc}]  # fmt: skip
    (folder / "mano_fits_15.json").write_text(json.dumps(fits))
    mesh = trimesh.creation.cylinder(radius=0.04, height=0.1, sections=24)
    mesh.apply_translation([0.01, 0.02, 0.03])
    red = np.linspace(20, 250, len(mesh.vertices)).round().astype(np.uint8)
    red[::5] = 0  # unobserved
    mesh.visual.vertex_colors = np.stack([red, red, red, np.full_like(red, 255)], axis=1)
    (folder / f"{obj}.ply").write_bytes(mesh.export(file_type="ply", encoding="ascii"))
    return {"pose": pose, "betas": betas, "mTc": mtc, "hTo": hto, "mesh": mesh, "red": red}


@pytest.fixture(scope="module")
def contactpose(tmp_path_factory) -> dict:
    root = tmp_path_factory.mktemp("contactpose")
    rng = np.random.default_rng(6)
    truth = {
        "mug": _write_grasp(root / "full1_use" / "mug", "mug", betas=rng.normal(0, 1.0, 10), rng=rng),
        "apple": _write_grasp(root / "full2_handoff" / "apple", "apple", moving=True, rng=rng),
    }
    _write_grasp(root / "full1_use" / "bowl", "bowl", rng=rng)  # dropped object
    _write_grasp(root / "full3_use" / "cup", "cup", valid=(True, True), rng=rng)  # two hands: dropped
    _write_grasp(root / "full3_use" / "hands", "hands", rng=rng)  # not an object
    return {"root": root, "truth": truth}


def test_contactpose_split_and_filtering(contactpose) -> None:
    names = lambda split: [g.object_name for g in list_contactpose_grasps(contactpose["root"], split)]  # noqa: E731
    assert names("test") == ["mug"]
    assert names("train") == ["apple"]
    assert names("all") == ["mug", "apple"]
    header = (contactpose["root"] / "full1_use" / "mug" / "mug.ply").read_text()[:400]
    assert "format ascii" in header and "property uchar red" in header


@pytest.mark.parametrize("obj", ["mug", "apple"])
def test_contactpose_sample_end_to_end(contactpose, mano_mean, mano_npz, obj) -> None:
    truth = contactpose["truth"][obj]
    split = "test" if obj == "mug" else "train"
    ds = ContactPoseDataset(contactpose["root"], mano_mean, split, num_points=40, seed=3)
    rec = ds.read(0)
    s = rec.sample
    assert rec.grasp.object_name == obj and all(a.dtype == np.float32 for a in s)
    assert s.points.shape == (40, 3) and len(set(rec.point_ids.tolist())) == 40  # without replacement

    # expected hand through an independent path: the model's own 15-PCA, flat_hand_mean=False layer
    pca_hand = load_mano(mano_npz, flat_hand_mean=False, use_pca=True, num_pca_comps=15)
    f = lambda x: torch.as_tensor(np.asarray(x, dtype=np.float32))[None]  # noqa: E731
    v_mano = pca_hand(f(truth["pose"][:3]), f(truth["pose"][3:]), betas=f(truth["betas"])).vertices[0].double()
    o_T_h = np.linalg.inv(_matrix(truth["hTo"])) if obj == "apple" else np.eye(4)
    o_T_m = o_T_h @ np.linalg.inv(_matrix(truth["mTc"]))
    centre = truth["mesh"].bounds.mean(0)
    expected = v_mano.numpy() @ o_T_m[:3, :3].T + o_T_m[:3, 3] - centre
    np.testing.assert_allclose(s.hand_verts, expected, atol=2e-5)

    # mean-shape parameters: exact for zero betas (apple); otherwise transl is the least-squares one (mug)
    refit = _pose_abs(mano_mean, s.global_orient, s.hand_pose, s.transl)
    if obj == "apple":
        np.testing.assert_allclose(refit, s.hand_verts, atol=2e-5)
    else:
        np.testing.assert_allclose((refit - s.hand_verts).mean(0), 0.0, atol=1e-6)
    full = pca_hand.full_hand_pose(f(truth["pose"][3:]))[0].numpy()
    np.testing.assert_allclose(s.hand_pose, full, atol=1e-5)

    # points are mesh vertices in the centred frame; contact = fit_sigmoid of the red channel, zeros kept
    np.testing.assert_allclose(s.points, truth["mesh"].vertices[rec.point_ids] - centre, atol=1e-6)
    processed = fit_sigmoid(truth["red"] / 255.0)
    np.testing.assert_allclose(s.contact, processed[rec.point_ids], atol=1e-6)
    assert processed.min() == 0 and abs(processed[truth["red"] > 0].min() - 0.05) < 1e-6
    assert abs(processed.max() - 0.95) < 1e-6
    assert np.all(s.contact[truth["red"][rec.point_ids] == 0] == 0)
    np.testing.assert_allclose(np.linalg.norm(s.normals, axis=1), 1.0, atol=1e-5)
    # more points than vertices: drawn with replacement; same seed, same draw
    big = read_contactpose_sample(rec.grasp, mano_mean, num_points=200, seed=3)
    assert big.sample.points.shape == (200, 3)
    np.testing.assert_array_equal(ds[0].points, s.points)


def test_contactpose_malformed_files(tmp_path, mano_mean, mano_flat) -> None:
    def fresh(name: str) -> Path:
        folder = tmp_path / name / "full1_use" / "mug"
        _write_grasp(folder, "mug")
        return folder

    folder = fresh("badjson")
    (folder / "mano_fits_15.json").write_text("[{not json")
    with pytest.raises(DatasetFormatError, match="mano_fits_15.json.*JSON"):
        read_contactpose_sample(folder, mano_mean)
    folder = fresh("shortpose")
    fits = json.loads((folder / "mano_fits_15.json").read_text())
    fits[1]["betas"] = [0.0] * 3
    (folder / "mano_fits_15.json").write_text(json.dumps(fits))
    with pytest.raises(DatasetFormatError, match="mano_fits_15.json.*betas"):
        read_contactpose_sample(folder, mano_mean)
    folder = fresh("noply")
    (folder / "mug.ply").unlink()
    with pytest.raises(DatasetFormatError, match=r"mug\.ply.*missing"):
        read_contactpose_sample(folder, mano_mean)
    folder = fresh("nocolour")
    trimesh.creation.box().export(folder / "mug.ply", file_type="ply", encoding="ascii")
    with pytest.raises(DatasetFormatError, match=r"mug\.ply.*colours"):
        read_contactpose_sample(folder, mano_mean)
    folder = fresh("badann")
    (folder / "annotations.json").write_text(json.dumps({"hands": [{"valid": True}]}))
    with pytest.raises(DatasetFormatError, match="annotations.json.*hands"):
        list_contactpose_grasps(tmp_path / "badann", "test")
    folder = fresh("badpose")
    fits = json.loads((folder / "mano_fits_15.json").read_text())
    fits[1]["mTc"] = {"translation": [0, 0]}
    (folder / "mano_fits_15.json").write_text(json.dumps(fits))
    with pytest.raises(DatasetFormatError, match="mano_fits_15.json.*mTc"):
        read_contactpose_sample(folder, mano_mean)
    with pytest.raises(ValueError, match="flat_hand_mean=False"):
        read_contactpose_sample(fresh("flat"), mano_flat)
    with pytest.raises(DatasetNotFoundError, match="full<participant>"):
        list_contactpose_grasps(tmp_path / "badjson" / "full1_use")
