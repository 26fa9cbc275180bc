"""Room-type groups used to filter 3D-FRONT rooms (the groups ATISS trains on)."""

from __future__ import annotations

# Group name -> 3D-FRONT `type` strings (lower case) belonging to it.
ROOM_GROUPS: dict[str, frozenset[str]] = {
    "living": frozenset({"livingroom", "livingdiningroom"}),
    "dining": frozenset({"diningroom", "livingdiningroom"}),
    "bedroom": frozenset({"bedroom", "masterbedroom", "secondbedroom"}),
    "library": frozenset({"library"}),
}
DEFAULT_ROOM_GROUPS: tuple[str, ...] = tuple(ROOM_GROUPS)


def room_groups(room_type: str) -> frozenset[str]:
    """The groups (living, dining, bedroom, library) a 3D-FRONT room type belongs to."""
    key = room_type.strip().lower()
    return frozenset(group for group, types in ROOM_GROUPS.items() if key in types)


def check_groups(groups: tuple[str, ...] | list[str]) -> tuple[str, ...]:
    """Validate group names; raises ValueError naming the unknown ones."""
    unknown = sorted(set(groups) - set(ROOM_GROUPS))
    if unknown:
        raise ValueError(f"unknown room group(s) {unknown}; known: {sorted(ROOM_GROUPS)}")
    return tuple(groups)
