"""``c2g eval``: the paper's ablation rows on one object set, with the peer metrics, a table and two figures."""

from __future__ import annotations

import logging
from typing import Annotated

import tyro

from c2g_core.evaluation import EvalConfig, report, run_eval

log = logging.getLogger(__name__)


def main(cfg: Annotated[EvalConfig, tyro.conf.arg(name="")]) -> None:
    """Evaluate the paper's ablation rows (Param2Mesh, Ours w/o PAP, Ours global opt, Ours, and GT, Ours (GT),
    Ours w/o PAP (GT) where GT grasps exist) on the same objects and seeds.

    Writes DIR/results.json (per-row metrics: dep_cm, vol_cm3, sd_mean_cm, sd_std_cm, cr_pct, div_cm, gsr_pct,
    egsr_pct, rgsr_pct; per-grasp records; the config), DIR/table.md (the paper's layout, with its published numbers
    beside ours), DIR/scatter_vol_sd.png (Ptr-Vol vs SD, Fig. 4), DIR/tsne_pose.png (t-SNE of pose parameters,
    Fig. 5) and DIR/poses.npz (the evaluated hand parameters).
    """
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    results = run_eval(cfg).to_dict()
    log.info("%s", report.format_rows(results["rows"]))
    log.info("wrote %s", cfg.out)


if __name__ == "__main__":
    tyro.cli(main)
