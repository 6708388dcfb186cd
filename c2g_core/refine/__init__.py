"""Refinement of predicted grasps: penetration-aware partial (PAP) and global optimisation."""

from c2g_core.refine.partial import PartPenetration as PartPenetration
from c2g_core.refine.partial import RefineConfig as RefineConfig
from c2g_core.refine.partial import RefineMode as RefineMode
from c2g_core.refine.partial import RefineResult as RefineResult
from c2g_core.refine.partial import RefineTrajectory as RefineTrajectory
from c2g_core.refine.partial import part_penetration as part_penetration
from c2g_core.refine.partial import refine_grasp as refine_grasp
from c2g_core.refine.partial import refine_preset as refine_preset
from c2g_core.refine.selection import BLOCK_NAMES as BLOCK_NAMES
from c2g_core.refine.selection import SELECTION_PRESETS as SELECTION_PRESETS
from c2g_core.refine.selection import SelectionConfig as SelectionConfig
from c2g_core.refine.selection import parameter_masks as parameter_masks
from c2g_core.refine.selection import select_blocks as select_blocks
