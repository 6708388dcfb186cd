"""Loss functions (pure, per-sample) and ``total_loss``."""

from c2g_core.losses.anatomy import joint_limit_loss as joint_limit_loss
from c2g_core.losses.consistency import contact_consistency_loss as contact_consistency_loss
from c2g_core.losses.contact import binarize_target as binarize_target
from c2g_core.losses.contact import contact_bce_loss as contact_bce_loss
from c2g_core.losses.contact import contact_dice_loss as contact_dice_loss
from c2g_core.losses.grip import grip_loss as grip_loss
from c2g_core.losses.hand_depth import hand_depth_loss as hand_depth_loss
from c2g_core.losses.kl import kl_to_standard_normal as kl_to_standard_normal
from c2g_core.losses.penetration import penetration_loss as penetration_loss
from c2g_core.losses.penetration import penetration_loss_from_interior as penetration_loss_from_interior
from c2g_core.losses.reconstruction import geodesic_rotation_loss as geodesic_rotation_loss
from c2g_core.losses.reconstruction import translation_loss as translation_loss
from c2g_core.losses.reconstruction import vertex_loss as vertex_loss
from c2g_core.losses.total import total_loss as total_loss
from c2g_core.losses.touch import part_touch_loss as part_touch_loss
