"""Viewer logic without a browser: GUI handles driven from Python (``.value =`` fires the callbacks, with
``ev.client`` None), assertions on the scene handles."""

from __future__ import annotations

import io
import threading
import time
import zipfile

import imageio.v3 as iio
import numpy as np
import pytest
import trimesh
import viser

from c2g_core.hand.topology import PART_NAMES
from c2g_core.refine import RefineConfig
from c2g_viz import scene
from c2g_viz.colors import STATE_LABELS, STATE_RGB, PointToVertexMap, contact_to_rgb, part_states
from c2g_viz.panels import PanelDefaults
from c2g_viz.refinement_view import BLOCK_NAMES
from c2g_viz.scene import split_faces_by_part
from c2g_viz.session import ClientSession, SessionConfig
from c2g_viz.uploads import UploadError, load_uploaded_object, safe_display_name
from c2g_viz.worker import LatestWorker


@pytest.fixture
def session(engine, mug):
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    s = ClientSession(engine, server, mug, PanelDefaults(("mug", "cube"), "mug", refine_steps=4, gif_frames=4),
                      SessionConfig(refine=RefineConfig(steps=4), gif_frames=4, gif_size=64,
                                    prefetch=False))  # fmt: skip
    yield s
    s.close()
    server.stop()


def test_contact_colormap_and_part_states() -> None:
    rgb = contact_to_rgb(np.array([0.0, 0.5, 1.0, np.nan, 7.0]))
    assert rgb.dtype == np.uint8 and rgb.shape == (5, 3)
    assert rgb[2, 0] > rgb[2, 2] and rgb[0, 2] > rgb[0, 0]  # hot is red, cold is blue
    np.testing.assert_array_equal(rgb[3], rgb[0])
    np.testing.assert_array_equal(rgb[4], rgb[2])
    counts = np.array([3, 0, 5, 0, 0, 0])
    blocks = np.array([False, False, False, True, False, False, False])  # only the index finger
    assert part_states(counts, blocks, PART_NAMES, BLOCK_NAMES) == [
        "penetrating", "frozen", "penetrating", "frozen", "frozen", "frozen"]  # fmt: skip
    blocks_all = np.ones(7, bool)
    assert part_states(np.zeros(6), blocks_all, PART_NAMES, BLOCK_NAMES) == ["optimised"] * 6


def test_hand_faces_split_by_part_cover_every_face(engine) -> None:
    faces, parts = engine.hand.faces.numpy(), engine.hand.parts.numpy()
    split = split_faces_by_part(faces, parts)
    assert len(split) == len(PART_NAMES) and sum(len(f) for f in split) == len(faces)
    assert all(len(f) for f in split)


def test_alpha_slider_updates_contact_and_hand(session) -> None:
    c0 = np.array(session.nodes.contact_points.colors)
    session.panel.gui_alpha.value = 1.0
    end = time.monotonic() + 60  # the slider's callback may hand the job to the worker after this line
    while np.array_equal(np.array(session.nodes.contact_points.colors), c0) and time.monotonic() < end:
        time.sleep(0.02)
    assert session.worker.wait(60)
    with session.lock:  # a frame is applied under the lock
        c1 = np.array(session.nodes.contact_points.colors)
        assert not np.array_equal(c0, c1)
        np.testing.assert_array_equal(c1, contact_to_rgb(session.frame.contact))
        np.testing.assert_allclose(session.nodes.raw_hand.vertices, session.frame.vertices, atol=1e-6)
    session.panel.gui_interp.value = "slerp"
    assert session.worker.wait(60)
    assert ("slerp", 100, ()) in session.cache  # (method, stop, PC slider steps: none with the tiny engine)


def test_latest_worker_runs_only_the_newest_job() -> None:
    gate, started, ran = threading.Event(), threading.Event(), []
    w = LatestWorker("test")
    w.submit(lambda: (started.set(), gate.wait(5), ran.append(0)))
    assert started.wait(5)
    for i in range(1, 6):
        w.submit(lambda i=i: ran.append(i))
    gate.set()
    assert w.wait(10)
    w.stop()
    assert ran == [0, 5]


def test_waking_the_idle_work_keeps_a_pending_job() -> None:
    """A new object wakes the prefetcher; a slider move queued just before must still run (it once was dropped)."""
    gate, started, ran, idle_runs = threading.Event(), threading.Event(), [], []

    def idle() -> bool:
        idle_runs.append(len(ran))
        return False  # nothing left to pre-compute

    w = LatestWorker("test", idle=idle)
    assert w.wait(5)
    w.submit(lambda: (started.set(), gate.wait(5), ran.append("load")))
    assert started.wait(5)
    w.submit(lambda: ran.append("slider"))
    w.wake()
    gate.set()
    assert w.wait(10)
    deadline = time.monotonic() + 5
    while idle_runs[-1:] != [2] and time.monotonic() < deadline:
        time.sleep(0.01)
    assert ran == ["load", "slider"]
    assert idle_runs[-1] == 2, idle_runs  # the idle work ran again after both jobs
    n = len(idle_runs)
    w.wake()
    deadline = time.monotonic() + 5
    while len(idle_runs) == n and time.monotonic() < deadline:
        time.sleep(0.01)
    w.stop()
    assert len(idle_runs) == n + 1  # a wake with nothing pending restarts finished idle work once


def test_sample_buttons_draw_new_seeds(session) -> None:
    z_b = session.z_b.copy()
    session.panel.gui_sample_b.value = True
    assert session.worker.wait(60)
    assert session.seed_b == 2 and session.panel.gui_seed_b.value == 2
    assert not np.allclose(session.z_b, z_b)
    session.panel.gui_seed_a.value = 7
    assert session.worker.wait(60)
    np.testing.assert_array_equal(session.z_a, session.engine.sample_latents(1, 7)[0])


def test_refinement_iteration_and_highlight(session) -> None:
    assert not session.nodes.refined_hand.visible
    session.panel.gui_mode.value = "global"
    session.panel.gui_run.value = True  # runs synchronously here
    view = session.refinement
    assert view is not None and view.num_steps == 4 and view.mode == "global"
    assert session.nodes.refined_hand.visible and session.panel.gui_iteration.max == 4
    np.testing.assert_allclose(session.nodes.refined_hand.vertices, view.vertices[4], atol=1e-6)
    session.panel.gui_iteration.value = 0
    np.testing.assert_allclose(session.nodes.refined_hand.vertices, view.vertices[0], atol=1e-6)
    states = part_states(view.part_counts[0], view.active_blocks[0], PART_NAMES, BLOCK_NAMES)
    assert session.nodes.refined_hand.colors == [STATE_RGB[s] for s in states]
    assert "Iteration 0 / 4" in session.panel.gui_parts_text.content
    session.panel.gui_highlight.value = False
    assert len(set(session.nodes.refined_hand.colors)) == 1
    for plot in (session.panel.gui_loss_plot, session.panel.gui_part_plot):  # x in iterations, not Unix time
        assert plot.scales["x"]["time"] is False and plot.axes[0]["label"] == "iteration"
        np.testing.assert_array_equal(plot.data[0], np.arange(5))
    total = np.log10(np.maximum(np.abs(view.losses["total"]), 1e-8))  # the loss plot shows log10, plain numbers
    np.testing.assert_allclose(session.panel.gui_loss_plot.data[1 + list(view.losses).index("total")], total)
    np.testing.assert_allclose(view.vertices[0], session.frame.vertices, atol=1e-5)  # starts at GraspNet's hand
    # moving the latent slider invalidates the trajectory
    session.panel.gui_alpha.value = 0.5
    assert session.worker.wait(60)
    assert session.refinement is None and not session.nodes.refined_hand.visible


def test_grasp_toggles(session) -> None:
    session.panel.gui_show_raw.value = False
    assert not session.nodes.raw_hand.visible
    session.panel.gui_translucent.value = True
    assert all(h.opacity is not None and h.opacity < 1 for h in session.nodes.raw_hand.parts)
    session.panel.gui_translucent.value = False
    assert all(h.opacity is None for h in session.nodes.raw_hand.parts)


def test_exports(session) -> None:
    session.panel.gui_export_gif.value = True
    name, data = session.last_export
    assert name.endswith(".gif")
    frames = iio.imread(data, index=None)
    assert frames.shape[:3] == (4, 64, 64)
    session.panel.gui_export_grasp.value = True
    name, data = session.last_export
    with zipfile.ZipFile(io.BytesIO(data)) as zf:
        assert set(zf.namelist()) == {"hand.ply", "scene.glb", "grasp.npz", "info.json"}
        npz = np.load(io.BytesIO(zf.read("grasp.npz")))
        assert npz["hand_verts"].shape == (1, session.engine.hand.num_verts, 3)
        assert npz["hand_pose"].shape == (1, 45) and npz["contact"].shape == (1, len(session.obj.points))
        hand = trimesh.load(io.BytesIO(zf.read("hand.ply")), file_type="ply", process=False)
        assert len(hand.vertices) == session.engine.hand.num_verts


def _surface(session) -> trimesh.Trimesh:
    """The object surface the page shows, decoded from its GLB."""
    return trimesh.load(io.BytesIO(session.nodes.object_mesh.glb_data), file_type="glb", force="mesh", process=False)


def test_the_contact_map_is_drawn_on_the_surface_with_a_colour_bar(session) -> None:
    pts = np.asarray(session.obj.points)
    contact = (pts[:, 2] - pts[:, 2].min()) / np.ptp(pts[:, 2])  # 0 at the bottom, 1 at the top
    scene.show_contact(session.nodes, contact)
    want = contact_to_rgb(PointToVertexMap(session.obj.vertices, session.obj.points)(contact))
    np.testing.assert_array_equal(np.asarray(_surface(session).visual.vertex_colors)[:, :3], want)
    assert len(np.unique(want, axis=0)) > 20  # a smooth heat map over the vertices, not one colour
    session.panel.gui_alpha.value = 1.0  # a slider move redraws the surface from the new map
    session.update_latent()
    want = contact_to_rgb(PointToVertexMap(session.obj.vertices, session.obj.points)(session.frame.contact))
    np.testing.assert_array_equal(np.asarray(_surface(session).visual.vertex_colors)[:, :3], want)
    # the points are a toggle, off by default, and smaller than their spacing
    assert session.nodes.contact_points.visible is False
    session.panel.gui_show_points.value = True
    session._show_visibility()
    assert session.nodes.contact_points.visible is True
    spacing = np.sqrt(session.obj.trimesh().area / len(session.obj.points))
    assert session.nodes.contact_points.point_size < spacing
    # colour bar: the heat map's stops; legend: the three part-state colours
    bar = session.panel.gui_colorbar.content
    for value in (0.0, 0.5, 1.0):
        assert "#%02x%02x%02x" % tuple(contact_to_rgb(np.array([value]))[0]) in bar
    legend = session.panel.gui_legend.content
    for state, rgb in STATE_RGB.items():
        assert "#%02x%02x%02x" % rgb in legend and STATE_LABELS[state] in legend


def test_bundled_dropdown_and_upload_replace_the_object(session) -> None:
    session.panel.gui_bundled.value = "cube"
    assert session.obj.name == "cube"
    assert len(_surface(session).vertices) == len(session.obj.vertices)
    assert len(np.asarray(session.nodes.contact_points.points)) == len(session.obj.points)
    buf = io.BytesIO()
    trimesh.creation.icosphere(subdivisions=2, radius=0.04).export(buf, file_type="stl")
    obj, warns = load_uploaded_object("../../etc/ball.stl", buf.getvalue(), max_bytes=10**7, num_points=256)
    assert obj.name == "ball" and obj.source_path is None and len(obj.points) == 256 and not warns
    session.set_object(obj)
    assert session.obj is obj and len(np.asarray(session.nodes.contact_points.points)) == 256


@pytest.mark.parametrize(
    ("name", "content", "match"),
    [("a.exe", b"MZ", "unsupported"), ("a.obj", b"", "empty"), ("a.obj", b"x" * 2000, "limit"),
     ("a.ply", b"not a ply", "does not look"), ("a.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n", "."),
     ("a.glb", b"glTFjunk", ".")],
)  # fmt: skip
def test_bad_uploads_are_refused(name, content, match) -> None:
    with pytest.raises(UploadError, match=match):
        load_uploaded_object(name, content, max_bytes=1000, num_points=64)


def test_bad_upload_through_the_button_keeps_the_session(session) -> None:
    obj = session.obj
    session.panel.gui_upload._impl.value = viser.UploadedFile("evil.obj", b"\x00\x01garbage")
    session._load_upload()  # what on_upload runs; the error becomes a notification
    assert session.obj is obj
    assert safe_display_name("../../x y$.obj") == "x_y"


def test_check_grasp_measures_the_shown_hand_and_goes_stale_when_it_changes(session) -> None:
    from c2g_core.metrics import check_grasps
    from c2g_viz.panels import CHECK_HINT

    faces = session.engine.hand.faces.numpy()
    assert session.panel.gui_check_text.content == CHECK_HINT
    session.panel.gui_check.value = True  # runs synchronously here
    expected = check_grasps(session.obj, session.frame.vertices[None], faces).describe(0)
    text = session.panel.gui_check_text.content
    assert text.startswith("**GraspNet hand**") and expected in text and " cm → " in text
    session.panel.gui_run.value = True  # a refined hand is shown now: the old check no longer describes it
    assert session.panel.gui_check_text.content == CHECK_HINT
    session.panel.gui_iteration.value = 2
    session.panel.gui_check.value = True
    view = session.refinement
    assert view is not None
    refined = check_grasps(session.obj, view.vertices[2][None], faces).describe(0)
    assert "iteration 2)**" in session.panel.gui_check_text.content and refined in session.panel.gui_check_text.content
    session.panel.gui_iteration.value = 3
    assert session.panel.gui_check_text.content == CHECK_HINT
    session.panel.gui_iteration.value = 2  # back to the checked hand: its check shows again
    assert refined in session.panel.gui_check_text.content


def test_the_camera_frames_the_object_at_half_the_view_height(session) -> None:
    """On load and on "Reset view" the object's bounding sphere spans half the view's height (any object size)."""
    from c2g_viz.render import camera_distance

    for extents in (np.array([0.1, 0.1, 0.1]), np.array([0.02, 0.03, 0.2])):
        fov = 1.3
        d = camera_distance(extents, fov)
        visible = 2 * d * np.tan(fov / 2)
        assert np.linalg.norm(extents) / visible == pytest.approx(0.5)
    cam = session.target.initial_camera
    cam.position = (5.0, 5.0, 5.0)
    session.panel.gui_reset_view.value = True  # fires the button's callback here
    want = camera_distance(np.asarray(session.obj.extents), float(getattr(cam, "fov", 0.0) or 1.3))
    assert np.linalg.norm(np.asarray(cam.position)) == pytest.approx(want, rel=1e-4)
    assert tuple(cam.look_at) == pytest.approx((0.0, 0.0, 0.0))


def test_an_upload_in_millimetres_asks_for_its_units_and_loads_with_them(session) -> None:
    buf = io.BytesIO()
    trimesh.creation.icosphere(subdivisions=2, radius=40.0).export(buf, file_type="stl")  # a 8 cm ball in mm
    with pytest.raises(UploadError, match="looks like millimetres: choose Units mm"):
        load_uploaded_object("ball.stl", buf.getvalue(), max_bytes=10**7, num_points=256)
    obj, _ = load_uploaded_object("ball.stl", buf.getvalue(), max_bytes=10**7, num_points=256, units="mm")
    assert np.max(obj.extents) == pytest.approx(0.08, rel=0.02)
    assert "auto" in session.panel.gui_upload_units.options and session.panel.gui_upload_units.value == "auto"


def test_the_selection_rule_and_its_thresholds_drive_pap(session) -> None:
    p = session.panel
    p.gui_rule.value = "official"
    assert (p.gui_finger_min.value, p.gui_palm_min.value) == (10, 70)  # the official code's thresholds
    p.gui_rule.value = "paper"
    assert (p.gui_finger_min.value, p.gui_palm_min.value) == (1, 1)
    p.gui_finger_min.value = p.gui_palm_min.value = 2000  # no part has that many vertices inside: nothing is freed
    session.run_refinement()
    view = session.refinement
    assert view is not None and (view.selection.finger_min, view.selection.palm_min) == (2000, 2000)
    assert not view.active_blocks[0].any()
    text = p.gui_parts_text.content
    assert "< finger_min 2000" in text and "< palm_min 2000" in text and "| why |" in text


def test_principal_direction_sliders_move_the_code(engine, mug, monkeypatch) -> None:
    from c2g_core.pipeline import LatentDirections

    d = engine.latent_dim
    dirs = LatentDirections(np.zeros(d), np.eye(d)[:2], np.array([1.5, 0.7]))
    monkeypatch.setattr(engine, "latent_directions", dirs)
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    s = ClientSession(engine, server, mug, PanelDefaults(("mug",), "mug", refine_steps=4, gif_frames=4),
                      SessionConfig(refine=RefineConfig(steps=4), gif_frames=4, gif_size=64, prefetch=False))
    try:
        assert len(s.panel.gui_directions) == 2
        before = s.frame.contact.copy()
        s.panel.gui_directions[0].value = 2.0
        s.update_latent()
        z = engine.interpolate(s.z_a, s.z_b, np.array([0.0]))[0] + np.eye(d)[0] * 3.0  # 2 σ of 1.5
        np.testing.assert_allclose(s.frame.contact, engine.decode_contact(mug, z[None])[0], atol=1e-6)
        assert not np.allclose(s.frame.contact, before)
        assert all(key[2] == (2.0, 0.0) for key in s.cache)  # the stops of the old codes were dropped
    finally:
        s.close()
        server.stop()


def test_a_multi_hypothesis_graspnet_gets_a_hand_selector(mug) -> None:
    import dataclasses as dc

    from c2g_core.networks import GraspNet
    from c2g_core.pipeline import GraspEngine
    from c2g_viz.panels import BEST_HYPOTHESIS
    from tests.viz.conftest import tiny_engine

    base = tiny_engine(vivid=False)
    grasp = GraspNet(dc.replace(base.graspnet.cfg, hypotheses=3), base.hand)
    engine = GraspEngine(base.hand, base.cvae, grasp, sdf_resolution=32)
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    s = ClientSession(engine, server, mug, PanelDefaults(("mug",), "mug", refine_steps=4, gif_frames=4),
                      SessionConfig(refine=RefineConfig(steps=4), gif_frames=4, gif_size=64, prefetch=False))
    try:
        choice = s.panel.gui_hypothesis
        assert choice is not None and choice.value == BEST_HYPOTHESIS and len(choice.options) == 4
        frame = s.frame
        assert len(frame.options) == 3 and f"hypothesis {frame.best + 1} of 3" in s.panel.gui_grasp_info.content
        picked = engine.predict_grasp(mug, frame.contact[None]).vertices[0]  # what GraspNet alone returns
        np.testing.assert_allclose(frame.vertices, picked, atol=1e-6)
        other = (frame.best + 1) % 3
        choice.value = f"hypothesis {other + 1}"
        s.update_latent()
        np.testing.assert_allclose(s.frame.vertices, frame.options[other][0], atol=1e-6)
        np.testing.assert_allclose(s.nodes.raw_hand.vertices, frame.options[other][0], atol=1e-6)
        assert not np.allclose(s.frame.vertices, picked)
    finally:
        s.close()
        server.stop()


def test_make_best_grasps_fills_the_results_with_the_default_pipeline(engine, mug) -> None:
    """"Make best grasps" runs `GraspEngine.synthesize` with the session's pipeline, shows the kept hands best first,
    takes the next seed on every click, and its hands hide (and stop being the checked hand) on another object."""
    from c2g_core.geometry import load_object
    from c2g_core.pipeline import SamplingConfig
    from c2g_viz.panels import NO_RESULTS

    best = SamplingConfig(num_grasps=3, candidates=2, rank_by="simulation", refine=RefineConfig(steps=2))
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    s = ClientSession(engine, server, mug, PanelDefaults(("mug", "cube"), "mug", best_grasps=3),
                      SessionConfig(refine=RefineConfig(steps=2), prefetch=False, best=best))  # fmt: skip
    try:
        p = s.panel
        assert s.results is None and s.result_nodes is None and p.gui_result_info.content == NO_RESULTS
        p.gui_make_best.value = True  # runs synchronously here
        want = engine.synthesize(mug, best)
        assert s.results is not None and s.result_nodes is not None and len(s.results) == 3
        np.testing.assert_allclose(s.results.hand_verts, want.hand_verts, atol=1e-6)
        np.testing.assert_allclose(s.result_nodes.vertices, want.hand_verts[0], atol=1e-6)
        assert p.gui_result.max == 2 and not p.gui_result.disabled and s.result_nodes.visible
        info = p.gui_result_info.content
        assert "grasp 0 of 3" in info and "of the ranking's simulations" in info
        p.gui_result.value = 2
        np.testing.assert_allclose(s.result_nodes.vertices, want.hand_verts[2], atol=1e-6)
        with s.lock:
            assert s._shown_hand()[2] == {"stage": "result", "grasp": 2}
        p.gui_best_count.value = 1
        p.gui_make_best.value = True  # the next seed, one grasp
        again = engine.synthesize(mug, best, k=1, seed=1)
        assert len(s.results) == 1 and p.gui_result.disabled
        np.testing.assert_allclose(s.result_nodes.vertices, again.hand_verts[0], atol=1e-6)
        s.set_object(load_object("cube", num_points=len(mug.points)))
        assert not s.result_nodes.visible
        with s.lock:
            assert s._shown_hand()[2]["stage"] == "graspnet"
    finally:
        s.close()
        server.stop()


def test_the_command_line_sets_what_make_best_grasps_runs() -> None:
    """`c2g-viz --best.*` takes c2g generate's pipeline options to "Make best grasps", and its hint names them."""
    import tyro

    from c2g_viz.cli import VizConfig, session_config
    from c2g_viz.panels import best_grasps_hint

    plain = session_config(tyro.cli(VizConfig, args=[]))
    assert plain.best == SessionConfig().best and plain.best.rank_workers is None  # c2g generate's default
    args = ["--best.prior", "neighbours", "--best.refine.w-touch", "2", "--best.refine.w-hand-sdf", "0.4",
            "--best.num-grasps", "4"]  # fmt: skip
    best = session_config(tyro.cli(VizConfig, args=args)).best
    assert (best.prior, best.refine.w_touch, best.refine.w_hand_sdf, best.num_grasps) == ("neighbours", 2.0, 0.4, 4)
    hint = best_grasps_hint(best)
    assert "codes of similar training objects" in hint and "keeps the contacts" in hint
    paper = session_config(tyro.cli(VizConfig, args=["--best.candidates", "1"])).best
    assert best_grasps_hint(paper).startswith("The paper's pipeline")
