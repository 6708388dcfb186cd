"""Hand models: MANO-layout linear blend skinning, loaders and anatomy."""

from c2g_core.hand.mano import UnsafePickleError as UnsafePickleError
from c2g_core.hand.mano import default_hand as default_hand
from c2g_core.hand.mano import load_mano as load_mano
from c2g_core.hand.mano import read_mano_dict as read_mano_dict
from c2g_core.hand.mano import read_mano_pickle as read_mano_pickle
from c2g_core.hand.mano import write_mano_npz as write_mano_npz
from c2g_core.hand.model import HandModel as HandModel
from c2g_core.hand.model import HandOutput as HandOutput
