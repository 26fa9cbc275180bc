"""Settings of the procedural house generator."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class ProceduralConfig:
    """Procedural house settings (metres).

    Args:
        variants_per_kind: distinct 3D-FUTURE-style models built per furniture kind.
        rooms_per_house: (min, max) rooms joined by doors in one house.
        side_range: (min, mode, max) of a room side (triangular distribution).
        l_shape_probability: chance that a room is an L (a rectangle less one corner).
        clutter_range: (min, max) of the per-room clutter level in [0, 1]; extra items are
            clutter x floor area / `area_per_extra_item`.
        ceiling_height, door_width, door_height: room and opening sizes.
        wall_gap: distance kept between furniture backs and walls.
    """

    variants_per_kind: int = 3
    rooms_per_house: tuple[int, int] = (1, 3)
    side_range: tuple[float, float, float] = (3.0, 4.5, 12.0)
    l_shape_probability: float = 0.35
    clutter_range: tuple[float, float] = (0.0, 1.0)
    area_per_extra_item: float = 2.5
    ceiling_height: float = 2.8
    door_width: float = 0.9
    door_height: float = 2.1
    wall_gap: float = 0.02
    placement_tries: int = 40
