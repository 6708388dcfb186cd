"""``c2g data synth|export|catalog``: make, export and catalog the C2G-Synth grasp dataset.

Examples::

    c2g data synth default --split test --shard all/1 --grasps-per-object 20 --out assets/data/grasps
    c2g data synth default --split train --shard all/53 --out assets/data/grasps   # resumable: rerun it
    c2g data synth smoke --split test --limit-objects 1 --out /tmp/grasps
    c2g data export --split test --limit 5 --out /tmp/export
    c2g data catalog --out assets/data/objects.json
    c2g data stats                                                        # what the dataset card reports
    c2g data verify assets/data/grasps/val/shard_000_of_001_seed1.npz      # regenerate a shard, compare bytes
    c2g data rejudge --splits test val --root assets/data/grasps        # robust hold rates into the shards
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Union

import tyro

from c2g_core.data.store import SplitBar
from c2g_core.objects.catalog import DEFAULT_CATALOG_PATH
from c2g_core.synth.filter import FilterConfig
from c2g_core.synth.optimise import OptimConfig
from c2g_core.synth.run import SynthConfig

SYNTH_PRESETS: dict[str, tuple[str, SynthConfig]] = {
    "default": ("Production settings of C2G-Synth (docs/dataset_card.md).", SynthConfig()),
    "smoke": (
        "Tiny run for tests: 4 hands, 30 steps, 1 round, loose filter, in-process.",
        SynthConfig(
            grasps_per_object=2, hands_per_object=4, max_rounds=1, iterations=30, workers=0,
            optim=OptimConfig(sdf_resolution_max=48, sdf_spacing=0.005),
            filter=FilterConfig(max_vol_cm3=50.0, max_depth_cm=5.0, min_eps=-1.0, max_sd_cm=100.0,
                                cradle_max_up=1.0, palm_out_test=False, axis_test=False),
        ),
    ),
}  # fmt: skip
"""Presets of ``c2g data synth``: name -> (description, config)."""

if TYPE_CHECKING:
    SynthPreset = SynthConfig
else:
    SynthPreset = tyro.extras.subcommand_type_from_defaults(
        defaults={k: c for k, (_, c) in SYNTH_PRESETS.items()},
        descriptions={k: d for k, (d, _) in SYNTH_PRESETS.items()},
    )


@dataclasses.dataclass(frozen=True)
class SynthCommand:
    """Synthesise grasps (optimiser + close-until-contact + physics filter) into resumable shards."""

    run: Annotated[SynthPreset, tyro.conf.arg(name="")]


@dataclasses.dataclass(frozen=True)
class ExportCommand:
    """Export kept grasps per object as object.obj + grasps.npz (the format c2g generate writes)."""

    split: str = "test"
    """Split to export: train, val or test."""
    limit: int | None = None
    """Export at most this many objects (in shard order); None for all."""
    out: Path = Path("export")
    """Output folder; one sub-folder per object."""
    root: Path = Path("assets/data/grasps")
    """Root of the grasp shards."""
    min_grasps_per_object: int | None = None
    """Export only objects with at least this many grasps; None: the split's grasp set (20 for val and test, 1 for
    train); 1 exports every object that has a grasp."""
    num_points: int = 2048
    """Object surface points per object (seeded) for the contact maps."""
    catalog: Path = DEFAULT_CATALOG_PATH
    """Object catalog JSON."""
    min_hold_rate: SplitBar = "split"
    """Export only grasps whose robust hold rates (gravity −z and palm-out, `c2g data rejudge`) are at least this;
    None exports them all; `split` (default) the split's grasp-set bar (0.75 for val and test, none for train until
    its robust top-up is done). The per-object minimum counts the grasps that remain."""


@dataclasses.dataclass(frozen=True)
class CatalogCommand:
    """Rebuild the object catalog (recipes split by object) as JSON."""

    out: Path
    """Output JSON file (required, so the shipped assets/data/objects.json is only replaced when named)."""
    seed: int = 0
    """Seed of the draw."""


@dataclasses.dataclass(frozen=True)
class StatsCommand:
    """Count and summarise the committed grasp shards per split (the dataset card's figures)."""

    splits: tuple[str, ...] = ("train", "val", "test")
    """Splits to summarise."""
    root: Path = Path("assets/data/grasps")
    """Root of the grasp shards."""
    catalog: Path = DEFAULT_CATALOG_PATH
    """Object catalog, for the objects of each split that reach 10 and 20 grasps and the split's grasp set (the
    objects with ≥ 20 grasps in val and test; `c2g data export`, the datasets and the GT rows of `c2g eval` use it)."""
    json: Path | None = None
    """Also write the full summary (per-shard counts, metric means/medians/p95, grasp types) to this file."""


@dataclasses.dataclass(frozen=True)
class VerifyCommand:
    """Regenerate committed shards from the settings recorded in them and check that they come out byte-identical."""

    shards: tyro.conf.Positional[tuple[Path, ...]]
    """Shard files to check (`assets/data/grasps/<split>/shard_<i>_of_<n>[_seed<s>].npz`)."""
    workers: int = 2
    """Worker processes (results do not depend on it)."""
    catalog: Path = DEFAULT_CATALOG_PATH
    """Object catalog JSON."""


@dataclasses.dataclass(frozen=True)
class RejudgeCommand:
    """Re-judge stored grasps with the robust simulation test and record their hold rates in the shards (in place,
    resumable: rerun the same command)."""

    splits: tuple[str, ...] = ("test", "val", "train")
    """Splits to re-judge, in this order."""
    shards: tuple[Path, ...] = ()
    """Re-judge only these shard files (instead of every shard of `splits`)."""
    root: Path | None = None
    """Root of the grasp shards whose splits are re-judged in place (required unless --shards names the files; the
    shipped dataset's root is assets/data/grasps)."""
    runs: int = 8
    """Perturbed simulations per grasp and gravity direction."""
    seed: int = 0
    """Seed of the perturbation set."""
    min_hold_rate: float = 0.5
    """Hold rate with gravity −z a grasp needs before its palm-out test runs (the grasp set's bar is applied when
    the shards are read)."""
    workers: int = 2
    """Worker processes (results do not depend on it)."""
    catalog: Path = DEFAULT_CATALOG_PATH
    """Object catalog JSON."""


DataCommand = Union[
    Annotated[SynthCommand, tyro.conf.subcommand("synth")],
    Annotated[ExportCommand, tyro.conf.subcommand("export")],
    Annotated[CatalogCommand, tyro.conf.subcommand("catalog")],
    Annotated[StatsCommand, tyro.conf.subcommand("stats")],
    Annotated[VerifyCommand, tyro.conf.subcommand("verify")],
    Annotated[RejudgeCommand, tyro.conf.subcommand("rejudge")],
]


def main(cfg: Annotated[DataCommand, tyro.conf.arg(name="")]) -> None:
    """Make (synth), export, catalog, summarise (stats) or regenerate and compare (verify) the C2G-Synth dataset."""
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    log = logging.getLogger(__name__)
    if isinstance(cfg, SynthCommand):
        from c2g_core.synth.run import run_synth  # noqa: PLC0415  (keeps --help fast)

        for path in run_synth(cfg.run):
            log.info("shard ready: %s", path)
    elif isinstance(cfg, ExportCommand):
        from c2g_core.data.export import export_split  # noqa: PLC0415
        from c2g_core.hand import default_hand  # noqa: PLC0415

        folders = export_split(default_hand(), cfg.root, cfg.split, cfg.out, cfg.limit, cfg.num_points, cfg.catalog,
                               cfg.min_grasps_per_object, cfg.min_hold_rate)
        log.info("exported %d objects to %s", len(folders), cfg.out)
    elif isinstance(cfg, StatsCommand):
        print_stats(cfg)
    elif isinstance(cfg, VerifyCommand):
        verify(cfg)
    elif isinstance(cfg, RejudgeCommand):
        rejudge(cfg)
    else:
        from c2g_core.objects.catalog import write_catalog  # noqa: PLC0415

        write_catalog(cfg.out, seed=cfg.seed)


def print_stats(cfg: StatsCommand) -> None:
    """Print one line per split (and write the JSON summary when asked)."""
    import json  # noqa: PLC0415

    from c2g_core.data.stats import summarize_split  # noqa: PLC0415
    from c2g_core.hand import default_hand  # noqa: PLC0415
    from c2g_core.hand.anatomy import palm_axes  # noqa: PLC0415

    hand = default_hand()  # the shards' hand model; its rest palm normal orients the approach directions
    palmar = palm_axes((hand.j_regressor @ hand.v_template).double().numpy())[2]
    report = {split: summarize_split(cfg.root, split, cfg.catalog, palmar) for split in cfg.splits}
    for split, r in report.items():
        passes = [f"{p['done']}/{p['total']} shards" + (f" (seed {s})" if s != "0" else "")
                  for s, p in r["passes"].items()]
        shards = ", ".join(passes) or "0 shards"
        line = f"{split:5s}: {shards}, {r['grasps']} grasps on {r['objects']} objects"
        if r["grasps"]:
            g = r["grasps_per_object"]
            line += (f" ({g['min']}–{g['max']} per object); vol {r['vol_cm3']['mean']:.2f} cm³, "
                     f"SD {r['sd_cm']['mean']:.2f} cm, ε > 0 {r['eps_positive_pct']:.0f} %; types {r['grasp_types']}")
        rb = r.get("robust", {})
        if rb.get("judged"):
            line += (f"; robust test: {rb['judged']} judged, hold rate mean {rb['hold_rate_mean']:.2f} (−z) and "
                     f"{rb['hold_rate_palm_mean'] or 0:.2f} (palm-out), {rb['passed']} ({rb['passed_pct']:.0f} %) hold "
                     f"in ≥ {rb['min_hold_rate']:.0%} of both")  # fmt: skip
            rc = r.get("robust_coverage")
            if rc:
                bars = ", ".join(f"≥ {b}: {n}" for b, n in rc["objects_with_at_least"].items())
                line += f"; with the robust filter, objects {bars}, grasp set {rc['grasp_set']['grasps']} grasps on " \
                        f"{rc['grasp_set']['objects']} objects"
        elif r["grasps"]:
            line += "; robust test: not re-judged yet"
        if r.get("approach_side_pct"):
            sides = " ".join(f"{k} {v:.0f}" for k, v in r["approach_side_pct"].items())
            line += f"; approach side % {sides}"
            if r["approach_resultant_median"] is not None:
                line += f", per-object resultant {r['approach_resultant_median']:.2f}"
        if r.get("catalog_objects"):
            bars = ", ".join(f"≥ {b}: {n}" for b, n in r["objects_with_at_least"].items())
            line += f"; of its {r['catalog_objects']} objects {bars}"
            gset = r["grasp_set"]
            if gset["min_grasps"] > 1:
                bar = r["grasp_set_min_hold_rate"]
                robust = f", both hold rates ≥ {bar:.2f}" if bar is not None else ""
                line += (f"; grasp set (≥ {gset['min_grasps']} each{robust}) {gset['grasps']} grasps on "
                         f"{gset['objects']} objects, left out: "
                         + ", ".join(f"{k} {v}" for k, v in gset["left_out"].items()))  # fmt: skip
        if r["in_progress_objects"]:
            line += f"; {len(r['in_progress_objects'])} objects of unfinished shards done"
        print(line)
    if cfg.json is not None:
        cfg.json.parent.mkdir(parents=True, exist_ok=True)
        cfg.json.write_text(json.dumps(report, indent=1) + "\n")


def _require_shard_files(paths: Sequence[Path]) -> None:
    """Refuse the first path that is not a file, before any work."""
    from c2g_core.errors import ArgumentError  # noqa: PLC0415

    missing = [p for p in paths if not p.is_file()]
    if missing:
        raise ArgumentError(f"{missing[0]}: no such shard file (see `c2g data stats` for what is committed)")


def verify(cfg: VerifyCommand) -> None:
    """Regenerate each shard and report; exits with status 1 when any differs."""
    from c2g_core.errors import ArgumentError  # noqa: PLC0415
    from c2g_core.synth.run import verify_shard  # noqa: PLC0415

    if not cfg.shards:
        raise ArgumentError("give one or more shard files, e.g. `c2g data verify assets/data/grasps/val/*.npz`")
    _require_shard_files(cfg.shards)
    bad = 0
    for path in cfg.shards:
        diff = verify_shard(path, workers=cfg.workers, catalog=cfg.catalog)
        bad += bool(diff)
        print(f"{path}: " + ("regenerated byte-identical" if not diff else f"DIFFERS in {', '.join(diff)}"))
    if bad:
        raise SystemExit(1)


def rejudge(cfg: RejudgeCommand) -> None:
    """Re-judge the chosen shards in place."""
    from c2g_core.data import store as gs  # noqa: PLC0415
    from c2g_core.errors import ArgumentError  # noqa: PLC0415
    from c2g_core.synth.rejudge import RejudgeConfig, rejudge_shard  # noqa: PLC0415

    rc = RejudgeConfig(runs=cfg.runs, seed=cfg.seed, min_hold_rate=cfg.min_hold_rate, workers=cfg.workers)
    if not cfg.shards and cfg.root is None:
        raise ArgumentError("give --root (e.g. assets/data/grasps) or --shards: c2g data rejudge rewrites shards in "
                            "place")  # fmt: skip
    paths = list(cfg.shards) or [p for split in cfg.splits for p in gs.list_shards(cfg.root, split)]
    _require_shard_files(paths)
    for path in paths:
        print(f"{path}: " + ("re-judged" if rejudge_shard(path, rc, cfg.catalog) else "already re-judged"),
              flush=True)


def entrypoint() -> None:
    """Run ``data`` as its own command (``python -m c2g_core.scripts.data``)."""
    tyro.cli(main)


if __name__ == "__main__":
    entrypoint()
