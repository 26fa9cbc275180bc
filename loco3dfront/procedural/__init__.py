"""Procedural 3D-FRONT-format houses: written to disk in the real schema, read back by the reader."""

from loco3dfront.procedural.config import ProceduralConfig
from loco3dfront.procedural.dataset import DatasetSummary, generate_dataset
from loco3dfront.procedural.furnish import PlacedFurniture
from loco3dfront.procedural.houses import HouseSpec, RoomSpec, generate_house
from loco3dfront.procedural.models import CatalogModel, build_catalog

__all__ = [
    "CatalogModel", "DatasetSummary", "HouseSpec", "PlacedFurniture", "ProceduralConfig", "RoomSpec",
    "build_catalog", "generate_dataset", "generate_house",
]
