"""Dataset side of c2g: objects, catalog and (later) grasp synthesis."""

from .catalog import CatalogConfig as CatalogConfig
from .catalog import CatalogEntry as CatalogEntry
from .catalog import build_catalog as build_catalog
from .catalog import build_catalog_entries as build_catalog_entries
from .catalog import read_catalog as read_catalog
from .catalog import read_catalog_entries as read_catalog_entries
from .catalog import write_catalog as write_catalog
from .objects import PYBULLET_NAMED as PYBULLET_NAMED
from .objects import ObjectMeshError as ObjectMeshError
from .objects import ObjectRecipe as ObjectRecipe
from .objects import blob_recipe as blob_recipe
from .objects import make_object_mesh as make_object_mesh
from .objects import named_recipe as named_recipe
from .objects import procedural_recipe as procedural_recipe
from .procedural import EXTRA_CATEGORIES as EXTRA_CATEGORIES
from .procedural import OBMAN_CATEGORIES as OBMAN_CATEGORIES
from .procedural import PROCEDURAL_CATEGORIES as PROCEDURAL_CATEGORIES
from .procedural import generate_procedural as generate_procedural
