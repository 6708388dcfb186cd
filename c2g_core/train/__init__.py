"""Training: configs and presets, augmentation, checkpoints (safetensors + YAML) and the trainer."""

from c2g_core.checkpoint import Checkpoint as Checkpoint
from c2g_core.checkpoint import NonFiniteCheckpointError as NonFiniteCheckpointError
from c2g_core.checkpoint import UnsafeCheckpointError as UnsafeCheckpointError
from c2g_core.checkpoint import latest_checkpoint as latest_checkpoint
from c2g_core.checkpoint import load_checkpoint as load_checkpoint
from c2g_core.checkpoint import load_model as load_model
from c2g_core.checkpoint import save_checkpoint as save_checkpoint
from c2g_core.train.augment import AugmentConfig as AugmentConfig
from c2g_core.train.augment import augment_batch as augment_batch
from c2g_core.train.augment import transform_grasps as transform_grasps
from c2g_core.train.augment import wrist_position as wrist_position
from c2g_core.train.config import ContactTrainConfig as ContactTrainConfig
from c2g_core.train.config import GraspTrainConfig as GraspTrainConfig
from c2g_core.train.config import Param2MeshTrainConfig as Param2MeshTrainConfig
from c2g_core.train.config import RunConfig as RunConfig
from c2g_core.train.config import TrainerConfig as TrainerConfig
from c2g_core.train.run import train as train
from c2g_core.train.synthetic import SyntheticDataConfig as SyntheticDataConfig
from c2g_core.train.synthetic import SyntheticGraspDataset as SyntheticGraspDataset
from c2g_core.train.trainer import Trainer as Trainer
from c2g_core.train.trainer import TrainResult as TrainResult
