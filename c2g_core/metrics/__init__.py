"""Evaluation metrics: penetration, simulation displacement, force closure, contact, diversity, success.

Nothing here imports pybullet at import time; ``simulation`` imports it inside its functions.
"""

from c2g_core.metrics.check import GraspChecks as GraspChecks
from c2g_core.metrics.check import check_grasps as check_grasps
from c2g_core.metrics.contact import CONTACT_THRESHOLD_M as CONTACT_THRESHOLD_M
from c2g_core.metrics.contact import contact_rate as contact_rate
from c2g_core.metrics.contact import grasps_in_contact as grasps_in_contact
from c2g_core.metrics.contact import min_signed_distance as min_signed_distance
from c2g_core.metrics.diversity import grasp_diversity as grasp_diversity
from c2g_core.metrics.force_closure import ForceClosureConfig as ForceClosureConfig
from c2g_core.metrics.force_closure import GraspContacts as GraspContacts
from c2g_core.metrics.force_closure import contact_wrenches as contact_wrenches
from c2g_core.metrics.force_closure import ferrari_canny_epsilon as ferrari_canny_epsilon
from c2g_core.metrics.force_closure import grasp_contacts as grasp_contacts
from c2g_core.metrics.force_closure import grasp_epsilons as grasp_epsilons
from c2g_core.metrics.force_closure import object_centre_radius as object_centre_radius
from c2g_core.metrics.force_closure import wrench_hull_epsilon as wrench_hull_epsilon
from c2g_core.metrics.penetration import ObjectVoxels as ObjectVoxels
from c2g_core.metrics.penetration import PenetrationConfig as PenetrationConfig
from c2g_core.metrics.penetration import PenetrationResult as PenetrationResult
from c2g_core.metrics.penetration import count_points_inside as count_points_inside
from c2g_core.metrics.penetration import measure_penetration as measure_penetration
from c2g_core.metrics.penetration import penetration_depth as penetration_depth
from c2g_core.metrics.penetration import penetration_volume as penetration_volume
from c2g_core.metrics.penetration import voxelize_object as voxelize_object
from c2g_core.metrics.robust import PerturbConfig as PerturbConfig
from c2g_core.metrics.robust import RobustSD as RobustSD
from c2g_core.metrics.robust import prepare_variants as prepare_variants
from c2g_core.metrics.robust import robust_displacements as robust_displacements
from c2g_core.metrics.simulation import AXIS_DIRECTIONS as AXIS_DIRECTIONS
from c2g_core.metrics.simulation import DEFAULT_CACHE_DIR as DEFAULT_CACHE_DIR
from c2g_core.metrics.simulation import PreparedObject as PreparedObject
from c2g_core.metrics.simulation import SimConfig as SimConfig
from c2g_core.metrics.simulation import VhacdConfig as VhacdConfig
from c2g_core.metrics.simulation import crop_hand_faces as crop_hand_faces
from c2g_core.metrics.simulation import prepare_object as prepare_object
from c2g_core.metrics.simulation import simulation_displacement as simulation_displacement
from c2g_core.metrics.simulation import simulation_displacements as simulation_displacements
from c2g_core.metrics.success import MAX_SD_CM as MAX_SD_CM
from c2g_core.metrics.success import MAX_VOL_CM3 as MAX_VOL_CM3
from c2g_core.metrics.success import expected_success_rate as expected_success_rate
from c2g_core.metrics.success import grasp_success as grasp_success
from c2g_core.metrics.success import robust_success as robust_success
from c2g_core.metrics.success import robust_success_rate as robust_success_rate
from c2g_core.metrics.success import success_rate as success_rate
