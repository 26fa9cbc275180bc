"""Held-out houses for judging generation in rooms no build or tuning reads."""

from loco3dfront.heldout.houses import DESIGNS, heldout_houses, write_heldout
from loco3dfront.heldout.models import HELDOUT_KINDS, heldout_catalog

__all__ = ["DESIGNS", "HELDOUT_KINDS", "heldout_catalog", "heldout_houses", "write_heldout"]
