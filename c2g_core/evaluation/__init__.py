"""Evaluation of the pipeline and its ablations (``c2g eval``): objects, rows, metrics, tables and figures.

* :mod:`~c2g_core.evaluation.config`: :class:`EvalConfig`;
* :mod:`~c2g_core.evaluation.objects`: the objects of a run (a split with its GT grasps, a folder, files);
* :mod:`~c2g_core.evaluation.rows`: the row registry (the paper's rows, ``pap-ranked``, and any a tool registers);
* :mod:`~c2g_core.evaluation.run`: :func:`run_eval` and its results;
* :mod:`~c2g_core.evaluation.report`: table.md, the scatter and t-SNE figures, poses.npz.
"""

from c2g_core.evaluation.config import PAPER_ROWS as PAPER_ROWS
from c2g_core.evaluation.config import EvalConfig as EvalConfig
from c2g_core.evaluation.objects import EvalObject as EvalObject
from c2g_core.evaluation.objects import objects_of_run as objects_of_run
from c2g_core.evaluation.objects import resolve_objects as resolve_objects
from c2g_core.evaluation.rows import Row as Row
from c2g_core.evaluation.rows import RowContext as RowContext
from c2g_core.evaluation.rows import RowGrasps as RowGrasps
from c2g_core.evaluation.rows import generate_rows as generate_rows
from c2g_core.evaluation.rows import get_row as get_row
from c2g_core.evaluation.rows import register_row as register_row
from c2g_core.evaluation.rows import registered_rows as registered_rows
from c2g_core.evaluation.rows import row_names as row_names
from c2g_core.evaluation.rows import table_order as table_order
from c2g_core.evaluation.run import EvalResults as EvalResults
from c2g_core.evaluation.run import GraspRecord as GraspRecord
from c2g_core.evaluation.run import RowSummary as RowSummary
from c2g_core.evaluation.run import run_eval as run_eval
