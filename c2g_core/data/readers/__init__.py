"""Readers of the real hand-object datasets, for users who have them: ObMan and ContactPose (on-disk formats in
each module's docstring)."""

from c2g_core.data.readers.contactpose import ContactPoseDataset as ContactPoseDataset
from c2g_core.data.readers.contactpose import fit_sigmoid as fit_sigmoid
from c2g_core.data.readers.contactpose import list_contactpose_grasps as list_contactpose_grasps
from c2g_core.data.readers.contactpose import read_contactpose_sample as read_contactpose_sample
from c2g_core.data.readers.obman import ObManDataset as ObManDataset
from c2g_core.data.readers.obman import UnsafeDatasetPickleError as UnsafeDatasetPickleError
from c2g_core.data.readers.obman import read_obman_sample as read_obman_sample
