"""The grasp data c2g trains and evaluates on: C2G-Synth storage, its torch Dataset, export and statistics, and
readers of ObMan and ContactPose.

The objects the grasps are made for live in :mod:`c2g_core.objects`, the synthesiser that makes them in
:mod:`c2g_core.synth`.
"""

from c2g_core.data.datasets import C2GSynthDataset as C2GSynthDataset
from c2g_core.data.datasets import collate_grasp_samples as collate_grasp_samples
from c2g_core.data.formats import DatasetFormatError as DatasetFormatError
from c2g_core.data.formats import DatasetNotFoundError as DatasetNotFoundError
from c2g_core.data.formats import HandFitError as HandFitError
from c2g_core.data.readers import ContactPoseDataset as ContactPoseDataset
from c2g_core.data.readers import ObManDataset as ObManDataset
from c2g_core.data.readers import UnsafeDatasetPickleError as UnsafeDatasetPickleError
from c2g_core.data.readers import fit_sigmoid as fit_sigmoid
from c2g_core.data.readers import list_contactpose_grasps as list_contactpose_grasps
from c2g_core.data.readers import read_contactpose_sample as read_contactpose_sample
from c2g_core.data.readers import read_obman_sample as read_obman_sample
