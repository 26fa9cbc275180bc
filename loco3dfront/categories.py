"""3D-FUTURE furniture categories and which of them a standing person can walk through.

Category and super-category strings are the real `model_info.json` values. 3D-FUTURE has no
plant or rug category; the procedural houses file those under the real super-category
"Others" with the categories "Plant" and "Rug".
"""

from __future__ import annotations

# Real 3D-FUTURE super-categories.
CABINET_SHELF_DESK = "Cabinet/Shelf/Desk"
BED = "Bed"
CHAIR = "Chair"
TABLE = "Table"
SOFA = "Sofa"
PIER_STOOL = "Pier/Stool"
LIGHTING = "Lighting"
OTHERS = "Others"

# Categories that never block walking: they hang above head height or lie flat on the floor.
NON_BLOCKING_CATEGORIES: frozenset[str] = frozenset({"pendant lamp", "ceiling lamp", "rug"})
# Categories that lie on the floor and are no obstacle at any height.
FLOOR_COVERING_CATEGORIES: frozenset[str] = frozenset({"rug"})


def blocks_walking(category: str | None) -> bool:
    """Whether furniture of this category can block a standing person (unknown: it can)."""
    return (category or "").strip().lower() not in NON_BLOCKING_CATEGORIES


def is_floor_covering(category: str | None) -> bool:
    """Whether furniture of this category is a floor covering (no obstacle at any height)."""
    return (category or "").strip().lower() in FLOOR_COVERING_CATEGORIES
