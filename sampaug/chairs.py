"""Procedural seating furniture written in the 3D-FUTURE layout.

Each chair is a union of boxes and cylinders (manifold3d through trimesh), so it is watertight.
Model space follows 3D-FUTURE: y up, metres, the seat front faces +Z and the origin is the floor
centre of the footprint. `write_procedural_chairs` writes `<future_dir>/<model_id>/raw_model.obj`, a
`procedural_chair.json` sidecar (seat height, seat rectangle, backrest; for tests only: fitting
never reads it, real 3D-FUTURE chairs have none) and merges entries into
`<future_dir>/model_info.json`.
"""

from __future__ import annotations

import json
import uuid
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import trimesh

from contract.atomic import atomic_write_json
from motion.seeding import item_rng

MODEL_INFO = "model_info.json"
MESH_FILE = "raw_model.obj"
SIDECAR_FILE = "procedural_chair.json"
# Parts overlap by this much so that the union has no coplanar, merely touching faces.
_OVERLAP = 0.004


@dataclass(frozen=True)
class ChairKind:
    """One kind of seat: its 3D-FUTURE labels and the ranges its dimensions are drawn from."""

    name: str
    super_category: str
    category: str
    seat_height: tuple[float, float]
    seat_width: tuple[float, float]
    seat_depth: tuple[float, float]
    seat_thickness: tuple[float, float]
    back_probability: float
    back_height: tuple[float, float]
    arms_probability: float
    base: str  # "legs", "pedestal" or "plinth"


# Labels are real 3D-FUTURE (super-)categories; it has no bench, so benches are bed-end stools.
KINDS: dict[str, ChairKind] = {
    k.name: k
    for k in (
        ChairKind("dining", "Chair", "Dining Chair", (0.43, 0.50), (0.40, 0.50), (0.40, 0.48),
                  (0.03, 0.06), 1.0, (0.35, 0.50), 0.2, "legs"),
        ChairKind("arm", "Sofa", "Armchair", (0.38, 0.46), (0.50, 0.65), (0.48, 0.58),
                  (0.10, 0.16), 1.0, (0.30, 0.45), 1.0, "plinth"),
        ChairKind("office", "Chair", "Lounge Chair / Cafe Chair / Office Chair", (0.42, 0.55),
                  (0.44, 0.52), (0.42, 0.50), (0.05, 0.09), 1.0, (0.35, 0.55), 0.5, "pedestal"),
        ChairKind("stool", "Pier/Stool", "Footstool / Sofastool / Bed End Stool / Stool",
                  (0.35, 0.50), (0.34, 0.50), (0.34, 0.50), (0.03, 0.08), 0.0, (0.0, 0.0), 0.0,
                  "legs"),
        ChairKind("barstool", "Chair", "Barstool", (0.62, 0.75), (0.34, 0.42), (0.34, 0.42),
                  (0.03, 0.06), 0.5, (0.20, 0.35), 0.0, "legs"),
        ChairKind("bench", "Pier/Stool", "Footstool / Sofastool / Bed End Stool / Stool",
                  (0.40, 0.50), (1.00, 1.60), (0.35, 0.45), (0.04, 0.08), 0.0, (0.0, 0.0), 0.0,
                  "legs"),
        ChairKind("sofa", "Sofa", "Three-Seat / Multi-seat Sofa", (0.38, 0.46), (1.60, 2.10),
                  (0.50, 0.60), (0.12, 0.20), 1.0, (0.35, 0.50), 1.0, "plinth"),
        ChairKind("loveseat", "Sofa", "Loveseat Sofa", (0.38, 0.46), (1.10, 1.45), (0.50, 0.60),
                  (0.12, 0.20), 1.0, (0.35, 0.50), 1.0, "plinth"),
    )
}


@dataclass(frozen=True)
class ChairSpec:
    """Dimensions of one procedural chair (metres, degrees); back/arm height 0 means none."""

    kind: str
    seat_height: float
    seat_width: float
    seat_depth: float
    seat_thickness: float
    back_height: float
    back_thickness: float
    back_tilt_deg: float
    arm_height: float
    arm_width: float
    leg_radius: float


@dataclass(frozen=True)
class ChairMetadata:
    """What a test needs to know about a generated chair, in its final model space."""

    kind: str
    seat_height: float
    seat_rect: tuple[float, float, float, float]  # x0, x1, z0 (rear), z1 (front) of the seat top
    back_front_z: float | None  # z of the backrest's front face at seat level; None: no back
    back_top: float | None
    back_tilt_deg: float
    has_arms: bool


@dataclass(frozen=True)
class GeneratedChair:
    """A chair written to disk."""

    model_id: str
    kind: ChairKind
    metadata: ChairMetadata
    obj_path: Path


def sample_chair_spec(rng: np.random.Generator, kind: ChairKind) -> ChairSpec:
    """Draw the dimensions of one chair of `kind`."""

    def draw(lo_hi: tuple[float, float]) -> float:
        return float(rng.uniform(*lo_hi))

    has_back = rng.random() < kind.back_probability
    has_arms = rng.random() < kind.arms_probability
    upholstered = kind.base == "plinth"
    return ChairSpec(
        kind=kind.name,
        seat_height=draw(kind.seat_height),
        seat_width=draw(kind.seat_width),
        seat_depth=draw(kind.seat_depth),
        seat_thickness=draw(kind.seat_thickness),
        back_height=draw(kind.back_height) if has_back else 0.0,
        back_thickness=float(rng.uniform(0.12, 0.20) if upholstered else rng.uniform(0.03, 0.06)),
        back_tilt_deg=float(rng.uniform(0.0, 15.0)),
        arm_height=float(rng.uniform(0.15, 0.25)) if has_arms else 0.0,
        arm_width=float(rng.uniform(0.10, 0.20) if upholstered else rng.uniform(0.04, 0.07)),
        leg_radius=float(rng.uniform(0.015, 0.03)),
    )


def _box(lo: tuple[float, float, float], hi: tuple[float, float, float]) -> trimesh.Trimesh:
    lo_a, hi_a = np.asarray(lo, float), np.asarray(hi, float)
    return trimesh.creation.box(extents=hi_a - lo_a,
                                transform=trimesh.transformations.translation_matrix((lo_a + hi_a) / 2))


def _vertical_cylinder(x: float, z: float, radius: float, y0: float, y1: float) -> trimesh.Trimesh:
    cylinder = trimesh.creation.cylinder(radius=radius, height=y1 - y0, sections=16)
    # trimesh cylinders run along z; turn them upright.
    cylinder.apply_transform(trimesh.transformations.rotation_matrix(-np.pi / 2, (1, 0, 0)))
    cylinder.apply_translation((x, (y0 + y1) / 2, z))
    return cylinder


def _base_parts(spec: ChairSpec, base: str, half_w: float, half_d: float) -> list[trimesh.Trimesh]:
    seat_bottom = spec.seat_height - spec.seat_thickness + _OVERLAP
    if base == "plinth":
        return [_box((-half_w + 0.02, 0.0, -half_d + 0.02), (half_w - 0.02, seat_bottom, half_d - 0.02))]
    if base == "pedestal":
        foot_height, foot_length = 0.05, 0.30
        parts = [_vertical_cylinder(0.0, 0.0, 0.03, foot_height - _OVERLAP, seat_bottom)]
        for i in range(5):
            foot = _box((0.0, 0.0, -0.02), (foot_length, foot_height, 0.02))
            foot.apply_transform(trimesh.transformations.rotation_matrix(2 * np.pi * i / 5, (0, 1, 0)))
            parts.append(foot)
        return parts
    inset = spec.leg_radius + 0.01
    return [
        _vertical_cylinder(sx * (half_w - inset), sz * (half_d - inset), spec.leg_radius, 0.0, seat_bottom)
        for sx in (-1, 1)
        for sz in (-1, 1)
    ]


def build_chair(spec: ChairSpec) -> tuple[trimesh.Trimesh, ChairMetadata]:
    """The watertight mesh of `spec` in 3D-FUTURE model space, and its metadata."""
    kind = KINDS[spec.kind]
    h, t = spec.seat_height, spec.seat_thickness
    half_w, half_d = spec.seat_width / 2, spec.seat_depth / 2
    outer_w = half_w + (spec.arm_width if spec.arm_height > 0 else 0.0)
    parts = [_box((-half_w, h - t, -half_d), (half_w, h, half_d))]
    parts += _base_parts(spec, kind.base, outer_w if kind.base == "plinth" else half_w, half_d)
    if spec.arm_height > 0:
        arm_bottom = 0.0 if kind.base == "plinth" else h - t
        for sign in (-1, 1):
            x0, x1 = sorted((sign * (half_w - _OVERLAP), sign * outer_w))
            parts.append(_box((x0, arm_bottom, -half_d), (x1, h + spec.arm_height, half_d)))
    back_front_z = back_top = None
    if spec.back_height > 0:
        back = _box((-outer_w, h - t, -half_d - spec.back_thickness),
                    (outer_w, h + spec.back_height, -half_d + _OVERLAP))
        # Tilt backwards about the line where the back's front face meets the seat top.
        tilt = trimesh.transformations.rotation_matrix(
            -np.radians(spec.back_tilt_deg), (1, 0, 0), point=(0.0, h, -half_d))
        back.apply_transform(tilt)
        parts.append(back)
        back_front_z, back_top = -half_d, h + spec.back_height * np.cos(np.radians(spec.back_tilt_deg))
    mesh = trimesh.boolean.union(parts, engine="manifold")
    # Origin at the floor centre of the footprint.
    lower, upper = mesh.bounds
    shift = np.array([-(lower[0] + upper[0]) / 2, -lower[1], -(lower[2] + upper[2]) / 2])
    mesh.apply_translation(shift)
    dx, dz = float(shift[0]), float(shift[2])
    metadata = ChairMetadata(
        kind=spec.kind,
        seat_height=h + float(shift[1]),
        seat_rect=(-half_w + dx, half_w + dx, -half_d + dz, half_d + dz),
        back_front_z=None if back_front_z is None else back_front_z + dz,
        back_top=back_top,
        back_tilt_deg=spec.back_tilt_deg if back_top is not None else 0.0,
        has_arms=spec.arm_height > 0,
    )
    return mesh, metadata


def _read_entries(path: Path) -> list[dict]:
    # Raw dicts rather than loco3dfront's ModelInfo: merging must keep foreign entries verbatim.
    if not path.exists():
        return []
    try:
        entries = json.loads(path.read_text())
    except json.JSONDecodeError as error:
        raise ValueError(f"{path}: not valid JSON ({error})") from error
    if not isinstance(entries, list) or not all(isinstance(e, dict) and "model_id" in e for e in entries):
        raise ValueError(f"{path}: expected a list of objects with a 'model_id'")
    return entries


def merge_model_info(path: Path, new_entries: list[dict]) -> None:
    """Add `new_entries` to `model_info.json`, keeping every other entry; written atomically.

    An existing entry with the same model_id is replaced, so rerunning a generator is idempotent.
    """
    new_ids = {e["model_id"] for e in new_entries}
    kept = [e for e in _read_entries(path) if e["model_id"] not in new_ids]
    atomic_write_json(path, kept + new_entries)


def write_procedural_chairs(
    future_dir: str | Path, count: int, seed: int, kinds: tuple[str, ...] = tuple(KINDS)
) -> list[GeneratedChair]:
    """Generate `count` chairs cycling through `kinds` into a 3D-FUTURE folder.

    Chair i is seeded from (seed, "chair-<i>") and gets a UUID model id drawn from that seed, so a
    rerun with the same seed rewrites the same chairs and replaces their own entries.
    """
    future_dir = Path(future_dir)
    future_dir.mkdir(parents=True, exist_ok=True)
    chairs, entries = [], []
    for i in range(count):
        kind = KINDS[kinds[i % len(kinds)]]
        rng = item_rng(seed, f"chair-{i:05d}")
        model_id = str(uuid.UUID(bytes=rng.bytes(16), version=4))
        mesh, metadata = build_chair(sample_chair_spec(rng, kind))
        model_dir = future_dir / model_id
        model_dir.mkdir(exist_ok=True)
        obj_path = model_dir / MESH_FILE
        mesh.export(obj_path, file_type="obj", include_normals=False, include_texture=False)
        atomic_write_json(model_dir / SIDECAR_FILE, asdict(metadata))
        chairs.append(GeneratedChair(model_id, kind, metadata, obj_path))
        entries.append({"model_id": model_id, "style": None, "theme": None, "material": None,
                        "super-category": kind.super_category, "category": kind.category})
    merge_model_info(future_dir / MODEL_INFO, entries)
    return chairs
