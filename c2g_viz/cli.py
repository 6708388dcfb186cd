"""The ``c2g-viz`` command: serve the explorer, or (``--export-gif``) render the latent interpolation and exit."""

from __future__ import annotations

import dataclasses
import logging
import time
import warnings
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Literal

import tyro

from c2g_core.allocator import keep_freed_memory
from c2g_core.atomic import write_bytes_atomic
from c2g_core.errors import ArgumentError, user_errors_as_one_line
from c2g_core.pipeline import COMMAND_SAMPLING, EngineConfig, SamplingConfig
from c2g_core.refine import RefineConfig
from c2g_core.scripts import help_text
from c2g_viz.refinement_view import VIEWER_REFINE

if TYPE_CHECKING:
    from c2g_viz.session import SessionConfig

help_text.install()
log = logging.getLogger("c2g_viz")

LOOPBACK = ("127.0.0.1", "localhost", "::1")


@dataclasses.dataclass(frozen=True)
class VizConfig:
    """Open the c2g explorer: contact-map latent space, GraspNet hands and the partial refinement, in a browser."""

    object: str = "mug"
    """Object mesh (.obj .ply .stl .off .glb) or the bare name of a bundled object (mug, duck, bunny, ...)."""
    units: Literal["m", "cm", "mm"] | None = None
    """Units of the object file. None: metres, and an object over 1 m or under 1 cm is refused with the units that
    would fit."""
    host: str = "127.0.0.1"
    """Address to listen on. Anything but the loopback address exposes the viewer to your network (warned)."""
    port: int = 8080
    """Port to listen on (viser tries the next ones if it is taken; the printed URL is the real one)."""
    seed_a: int = 0
    """Seed of the first latent code z_A."""
    seed_b: int = 1
    """Seed of the second latent code z_B."""
    interpolation: Literal["linear", "slerp"] = "linear"
    """Latent interpolation of --export-gif."""
    export_gif: Path | None = None
    """Write the A → B interpolation to this GIF and exit (offscreen: no server, no browser)."""
    grasps: Path | None = None
    """Open a folder `c2g generate --out` wrote: its object.obj (instead of --object), each grasp of grasps.npz with
    its metrics from summary.json, and Check grasp on each."""
    frames: int = 24
    """Frames of the exported GIF (--export-gif and the "Export GIF" button)."""
    size: int = 512
    """Side of the exported GIF, pixels."""
    renderer: Literal["auto", "egl", "osmesa", "matplotlib"] = "auto"
    """Offscreen renderer of GIFs: auto tries pyrender with EGL, then OSMesa, then matplotlib."""
    max_upload_mb: float = 20.0
    """Largest mesh accepted by "Load object"."""
    shadows: bool = True
    """Shadows in the browser view (turn off for slow software-GL browsers)."""
    refine: RefineConfig = VIEWER_REFINE
    """Refinement settings of "Run refinement": the paper's plus a hand-in-object weight of 10 (the panel's
    initial "Steps" and "Hand-in-object weight"; the panel sets the mode and the selection rule)."""
    best: SamplingConfig = COMMAND_SAMPLING
    """What "Make best grasps" runs, with c2g generate's options: its default pipeline (num-grasps is the panel's
    initial "Grasps"; each click takes the next seed, starting at seed). A candidates of 1 is the paper's pipeline;
    prior neighbours with refine.w-touch 2 and refine.w-hand-sdf 0.4 are the two changes that make one hand per
    grasp hold most often on val."""
    engine: Annotated[EngineConfig, tyro.conf.arg(name="")] = EngineConfig()
    """Weights and hand."""


def _load_engine(cfg: VizConfig):
    from c2g_core.pipeline import load_engine  # noqa: PLC0415

    engine = load_engine(cfg.engine)
    engine.refine_pool(cfg.best.refine.processes)  # "Make best grasps" refines in them; they start now
    return engine


def _load_object(cfg: VizConfig):
    from c2g_core.geometry import load_object  # noqa: PLC0415
    from c2g_core.geometry.objects import ObjectScaleWarning, require_hand_scale  # noqa: PLC0415

    with warnings.catch_warnings():
        if cfg.units is None:  # the size check below says what to do
            warnings.simplefilter("ignore", ObjectScaleWarning)
        obj = load_object(cfg.object, units=cfg.units or "m", num_points=cfg.engine.num_points)
    if cfg.units is None:
        require_hand_scale(obj, cfg.object)
    return obj


def export_gif(cfg: VizConfig) -> Path:
    """Render the interpolation between z_A(seed_a) and z_B(seed_b) to ``cfg.export_gif``."""
    from c2g_viz.export import interpolation_gif  # noqa: PLC0415

    assert cfg.export_gif is not None
    if cfg.frames < 2:
        raise ArgumentError(f"--frames must be at least 2, got {cfg.frames}")
    obj, engine = _load_object(cfg), _load_engine(cfg)
    z_a, z_b = engine.sample_latents(1, cfg.seed_a)[0], engine.sample_latents(1, cfg.seed_b)[0]
    t = time.perf_counter()
    data, backend = interpolation_gif(engine, obj, z_a, z_b, cfg.frames, cfg.size, cfg.interpolation, cfg.renderer)
    out = cfg.export_gif
    write_bytes_atomic(out, data)
    print(f"c2g-viz: wrote {out} ({cfg.frames} frames, {cfg.size}×{cfg.size}, {backend}, "
          f"{time.perf_counter() - t:.1f} s)")  # fmt: skip
    return out


def session_config(cfg: VizConfig) -> SessionConfig:
    """The viewer session's settings that ``cfg`` gives."""
    from c2g_viz.session import SessionConfig  # noqa: PLC0415

    return SessionConfig(refine=cfg.refine, gif_frames=cfg.frames, gif_size=min(cfg.size, 512),
                         gif_backend=cfg.renderer, max_upload_bytes=int(cfg.max_upload_mb * 1e6),
                         num_points=cfg.engine.num_points, best=cfg.best)  # fmt: skip


def serve(cfg: VizConfig) -> None:
    """Serve the viewer until Ctrl-C."""
    import viser  # noqa: PLC0415

    from c2g_core.geometry import resolve_object_path  # noqa: PLC0415
    from c2g_viz.app import ViewerApp, bundled_labels  # noqa: PLC0415

    if cfg.host not in LOOPBACK:
        log.warning("c2g-viz: listening on %s: anyone who can reach this machine can open the viewer and upload "
                    "meshes to it", cfg.host)  # fmt: skip
    results = None
    if cfg.grasps is not None:
        from c2g_viz.results import load_generated  # noqa: PLC0415

        results = load_generated(cfg.grasps, num_points=cfg.engine.num_points)
        obj, engine, path = results.obj, _load_engine(cfg), cfg.grasps / "object.obj"
        label = f"{cfg.grasps.name}/object.obj"
    else:
        obj, engine = _load_object(cfg), _load_engine(cfg)
        path = resolve_object_path(cfg.object)
        labels = bundled_labels()
        label = next((k for k, v in labels.items() if v == path.name and path.parent.name == "objects"), path.stem)
    scfg = session_config(cfg)
    server = viser.ViserServer(host=cfg.host, port=cfg.port, label="c2g-viz", verbose=False)
    ViewerApp(server, engine, obj, label, scfg, seed_a=cfg.seed_a, seed_b=cfg.seed_b, shadows=cfg.shadows,
              object_source=str(path), results=results)  # fmt: skip
    shown = "127.0.0.1" if cfg.host in ("0.0.0.0", "::") else cfg.host
    print(f"c2g-viz: open http://{shown}:{server.get_port()}/ in a browser (Ctrl-C to stop)", flush=True)
    try:
        while True:
            time.sleep(1.0)
    except KeyboardInterrupt:
        pass
    finally:
        server.stop()


def main(cfg: VizConfig) -> None:
    """Run the viewer (or the GIF export) for ``cfg``."""
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    if cfg.export_gif is not None:
        export_gif(cfg)
    else:
        serve(cfg)


def entrypoint() -> None:
    """Run ``c2g-viz``."""
    keep_freed_memory()
    cfg = tyro.cli(VizConfig)
    with user_errors_as_one_line("c2g-viz"):
        main(cfg)


if __name__ == "__main__":
    entrypoint()
