"""The objects of C2G-Synth: recipes (procedural shapes, pybullet_data meshes, blobs), their meshes, the catalog."""

from c2g_core.objects.catalog import CatalogConfig as CatalogConfig
from c2g_core.objects.catalog import CatalogEntry as CatalogEntry
from c2g_core.objects.catalog import build_catalog as build_catalog
from c2g_core.objects.catalog import build_catalog_entries as build_catalog_entries
from c2g_core.objects.catalog import read_catalog as read_catalog
from c2g_core.objects.catalog import read_catalog_entries as read_catalog_entries
from c2g_core.objects.catalog import write_catalog as write_catalog
from c2g_core.objects.procedural import EXTRA_CATEGORIES as EXTRA_CATEGORIES
from c2g_core.objects.procedural import OBMAN_CATEGORIES as OBMAN_CATEGORIES
from c2g_core.objects.procedural import PROCEDURAL_CATEGORIES as PROCEDURAL_CATEGORIES
from c2g_core.objects.procedural import generate_procedural as generate_procedural
from c2g_core.objects.recipes import PYBULLET_NAMED as PYBULLET_NAMED
from c2g_core.objects.recipes import ObjectMeshError as ObjectMeshError
from c2g_core.objects.recipes import ObjectRecipe as ObjectRecipe
from c2g_core.objects.recipes import blob_recipe as blob_recipe
from c2g_core.objects.recipes import build_recipe_mesh as build_recipe_mesh
from c2g_core.objects.recipes import named_recipe as named_recipe
from c2g_core.objects.recipes import procedural_recipe as procedural_recipe
