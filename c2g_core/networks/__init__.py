"""The networks: PointNet encoder, ContactCVAE (stage 1), GraspNet (stage 2) and the Param2Mesh baseline."""

from c2g_core.networks.contact_cvae import ConditionFeatures as ConditionFeatures
from c2g_core.networks.contact_cvae import ContactCVAE as ContactCVAE
from c2g_core.networks.contact_cvae import ContactCVAEConfig as ContactCVAEConfig
from c2g_core.networks.contact_cvae import ContactCVAEOutput as ContactCVAEOutput
from c2g_core.networks.contact_cvae import ContactLossWeights as ContactLossWeights
from c2g_core.networks.graspnet import GraspLossWeights as GraspLossWeights
from c2g_core.networks.graspnet import GraspNet as GraspNet
from c2g_core.networks.graspnet import GraspNetConfig as GraspNetConfig
from c2g_core.networks.hand_head import HandPrediction as HandPrediction
from c2g_core.networks.param2mesh import Param2Mesh as Param2Mesh
from c2g_core.networks.param2mesh import Param2MeshConfig as Param2MeshConfig
from c2g_core.networks.param2mesh import Param2MeshLossWeights as Param2MeshLossWeights
from c2g_core.networks.param2mesh import Param2MeshOutput as Param2MeshOutput
from c2g_core.networks.pointnet import PointNetEncoder as PointNetEncoder
from c2g_core.networks.pointnet import PointNetEncoderConfig as PointNetEncoderConfig
from c2g_core.networks.pointnet import PointNetOutput as PointNetOutput
