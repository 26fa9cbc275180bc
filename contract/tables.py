"""The tables of the two datasets and of the model's samples: the contract itself.

`docs/schema.md` is generated from this module (`python -m pipelines schema`); a test keeps the
two in step. A column rename or removal bumps the major `SCHEMA_VERSION`, an added column the
minor one.
"""

from __future__ import annotations

from dataclasses import dataclass

import pyarrow as pa

from contract.schema import Column, TableSchema, version_tuple
from motion.features import FEATURE_DIM
from motion.root import INTERACTION_DIM, ROOT_DIM
from motion.skeleton import NUM_JOINTS

LOCO3DFRONT = "loco3dfront"
SAMPAUG = "sampaug"
MODEL = "model"

F32, F64, I32, U8 = pa.float32(), pa.float64(), pa.int32(), pa.uint8()
STR, BOOL = pa.string(), pa.bool_()
TEXTS = pa.list_(pa.string())
FRAMES = "num_frames"


def _rejects(dataset: str, name: str, doc: str, item: str) -> TableSchema:
    columns = (Column("item", STR, item), Column("reason", STR, "why it was dropped (counted in the manifest)"),
               Column("details", STR, "the message"))
    return TableSchema(dataset, name, doc, columns, key=("item", "reason"))


TEXTS_COLUMN = Column("texts", TEXTS, "captions (mirrored for mirrored rows)")
FPS_COLUMN = Column("fps", F32, "frames per second (20)")


def _joints_world(frame: str) -> Column:
    return Column("joints_world", F32, f"22 SMPL joints in HumanML3D order, {frame}, recovered from `features` "
                                       "and mapped by canonical_to_world", (FRAMES, NUM_JOINTS, 3))


ROOT_DOC = "[x, y, z, cos(theta), sin(theta)] of the pelvis in the canonical motion frame"
CANONICAL_TO_WORLD = Column("canonical_to_world", F64, "row-major: canonical motion frame (first frame's pelvis at "
                            "the xz origin, facing +z) -> world frame", (4, 4))

ROOMS = TableSchema(LOCO3DFRONT, "rooms", "one row per room and mirror (the mirrored room has x negated)", (
    Column("room_id", STR, "<house JSON stem>_<room instanceid> (ATISS)"),
    Column("mirrored", BOOL, "true for the room with x negated (the frame of mirrored pairs)"),
    Column("split", STR, "train/val/test, by house"),
    Column("room_type", STR, "3D-FRONT room type"),
    Column("house_path", STR, "source house JSON, relative to the build's --front folder (manifest extra.front)"),
    Column("instance_id", STR, "the room's instanceid in that JSON"),
    Column("floor_height", F64, "world y of the floor (m); pairs' canonical_to_world lifts motions onto it"),
    Column("area_m2", F64, "floor polygon area"),
    Column("num_furniture", I32, "valid furniture instances read"),
    Column("resolution", F64, "cell size (m)"),
    Column("origin_x", F64, "world x of cell (0, 0)'s outer corner"),
    Column("origin_z", F64, "world z of cell (0, 0)'s outer corner"),
    Column("center_x", F64, "world x of the grid centre"),
    Column("center_z", F64, "world z of the grid centre"),
    Column("height", I32, "rows H (along +z)"),
    Column("width", I32, "columns W (along +x)"),
    Column("floor", U8, "1 where the cell centre is inside the floor polygon", ("height", "width")),
    Column("walkable", U8, "floor minus footprints of furniture a standing person cannot pass", ("height", "width")),
    Column("signed_distance", F32, "m, + in walkable cells (distance to non-walkable), - outside", ("height", "width")),
    Column("height_min", F32, "m above floor, lowest occupied obstacle height (+inf: none)", ("height", "width")),
    Column("height_max", F32, "m above floor, highest occupied obstacle height (-inf: none)", ("height", "width")),
), key=("room_id", "mirrored"))
ROOM_REJECTS = _rejects(LOCO3DFRONT, "room_rejects", "houses and rooms the rooms stage dropped",
                        "house JSON name (or room id)")
PAIRS = TableSchema(LOCO3DFRONT, "pairs", "one locomotion clip placed collision-free in one room", (
    Column("sample_id", STR, "<motion_id>@<room_id>, '#M' appended for the mirrored room"),
    Column("motion_id", STR, "clip id (HumanML3D id, _<first>_<end> for caption sub-clips, M prefix mirrored)"),
    Column("source_motion_id", STR, "the HumanML3D motion file the clip comes from"),
    Column("room_id", STR, "rooms.room_id; with `mirrored` it names the rooms row (the mirrored room frame)"),
    Column("mirrored", BOOL, "left-right mirrored motion, captions and room (x negated)"),
    Column("split", STR, "train/val/test: disjoint by motion and by room"),
    TEXTS_COLUMN,
    FPS_COLUMN,
    Column(FRAMES, I32, "N: frames of joints_world, root and features (HumanML3D's new_joints length)"),
    _joints_world("room frame (mirrored room frame for mirrored rows)"),
    Column("root", F32, ROOT_DOC, (FRAMES, ROOT_DIM)),
    Column("features", F32, "HumanML3D features", (FRAMES, FEATURE_DIM)),
    CANONICAL_TO_WORLD,
    Column("start_root", F32, "root[0]", (ROOT_DIM,)),
    Column("goal_root", F32, "root[N-1]", (ROOT_DIM,)),
), key=("sample_id",))
REJECTS = _rejects(LOCO3DFRONT, "rejects", "motions and clips the pairs stage dropped", "motion or clip id")

CHAIRS = TableSchema(SAMPAUG, "chairs", "seating models that load and are watertight (after repair)", (
    Column("model_id", STR, "3D-FUTURE model id (folder of raw_model.obj under the manifest's extra.future)"),
    Column("split", STR, "train/val/test: samples of a split only use chairs of that split"),
    Column("category", STR, "model_info.json category"),
    Column("super_category", STR, "model_info.json super-category"),
    Column("repair", STR, "watertight repair applied before fitting (none, fill_holes, component_union, "
                          "voxel_remesh)"),
    Column("num_faces", I32, "faces of the watertight mesh"),
    Column("volume_m3", F64, "its volume"),
    Column("bounds", F64, "min xyz, max xyz of the watertight mesh (model space, m)", (2, 3)),
), key=("model_id",))
CHAIR_REJECTS = _rejects(SAMPAUG, "chair_rejects", "seating models that cannot be repaired", "model id")
INTERACTIONS = TableSchema(SAMPAUG, "interactions", "one sitting sub-sequence fitted to one chair", (
    Column("sample_id", STR, "segment_id, with the M prefix for the mirrored sample"),
    Column("segment_id", STR, "<take_id>_<segment type>_<k> (the original segment)"),
    Column("take_id", STR, "the SAMP take (file stem)"),
    Column("segment_type", STR, "walk_then_sit, stand_up_then_sit, stand_up_from_sitting or walk_from_sitting"),
    Column("mirrored", BOOL, "left-right mirrored motion, captions and chair (x negated)"),
    Column("split", STR, "train/val/test, by take (and chairs by chair)"),
    TEXTS_COLUMN,
    FPS_COLUMN,
    Column(FRAMES, I32, "N: frames of every per-frame column (from N + 1 take frames, HumanML3D's new_joints "
                        "convention)"),
    Column("take_start_frame", I32, "first take frame of the segment (20 fps)"),
    Column("take_end_frame", I32, "end (exclusive) take frame: take_end_frame - take_start_frame = N + 1"),
    Column("seated_frames", I32, "sample frames (0..N-1) where the body sits on the chair (fitted and verified)",
           (None,)),
    _joints_world("world frame (the take's floor y = 0, where the chair is placed; x negated for mirrored rows)"),
    Column("features", F32, "HumanML3D features", (FRAMES, FEATURE_DIM)),
    Column("root", F32, ROOT_DOC, (FRAMES, ROOT_DIM)),
    Column("interaction", F32, "[x, y, z, sin(theta), cos(theta)] of the pelvis + the 263 features (paper 3.4)",
           (FRAMES, INTERACTION_DIM)),
    CANONICAL_TO_WORLD,
    Column("model_id", STR, "3D-FUTURE model id of the chair (chairs.model_id)"),
    Column("object_category", STR, "the chair's model_info.json category"),
    Column("object_to_world", F64, "row-major: vertices of <future>/<model_id>/raw_model.obj -> world frame "
                                   "(rotation, uniform and height scale, translation, mirror included)", (4, 4)),
    Column("bps_object", F32, "distance (m) from each point of the manifest's extra.bps.basis, centred at "
                              "bps_center, to the chair surface, in the canonical frame (1024 points)", (None,)),
    Column("bps_center", F64, "the chair's bounding-box centre in the canonical frame", (3,)),
    Column("start_interaction", F32, "interaction[0]", (INTERACTION_DIM,)),
    Column("start_root", F32, "root[0]", (ROOT_DIM,)),
    Column("goal_root", F32, "root[N-1]: the pelvis goal", (ROOT_DIM,)),
    Column("fit_yaw", F64, "chair yaw of the fit (rad, before mirroring)"),
    Column("fit_scale", F64, "uniform scale"),
    Column("fit_height_scale", F64, "height scale"),
    Column("fit_losses", STR, "JSON of the fit's losses over the seated frames of its group (m, fractions)"),
    Column("verify_contact_distance", F64, "independent check on the stored joints: mean |sdf| of contact "
                                           "points (m)"),
    Column("verify_penetrating_fraction", F64, "fraction of seated frames with a proxy point deeper than 3 cm"),
    Column("verify_max_depth", F64, "deepest proxy point inside the chair (m)"),
    Column("verify_seat_hit_fraction", F64, "fraction of seated frames with the seat found below the pelvis"),
    Column("recovery_residual", F64, "largest distance (m) between joints_world and the take's retargeted joints"),
), key=("sample_id",))
SAMPAUG_REJECTS = _rejects(SAMPAUG, "rejects", "takes, fits and segments the interactions stage dropped",
                           "take id, segment id, or <segment group>/<model id> for a rejected fit")

NAV_SAMPLES = TableSchema(MODEL, "nav_samples", "generated root trajectories, one per pair (python -m pipelines "
                          "sample)", (
    Column("sample_id", STR, "the pair's sample_id"),
    Column("text", STR, "the caption the trajectory was generated from"),
    Column(FRAMES, I32, "N: frames of the pair"),
    Column("root", F32, ROOT_DOC + "; start and goal imposed", (FRAMES, ROOT_DIM)),
    Column("root_predicted", F32, "the model's own x0 at the last denoising step, before the imposition (goal "
                                  "errors are measured on it)", (FRAMES, ROOT_DIM)),
), key=("sample_id",))

NETWORK_JOINTS = Column("joints_network", F32, "the network's own joints (of its features' root-relative positions), "
                        "canonical frame, before the body is put on the skeleton", (FRAMES, NUM_JOINTS, 3))
BODY_SAMPLES = TableSchema(MODEL, "body_samples", "generated whole-body motions, one per row they answer (python -m "
                           "pipelines lift)", (
    Column("sample_id", STR, "the row it answers (a pair's sample_id for lifted navigation)"),
    Column("text", STR, "the caption the motion was generated from"),
    Column(FRAMES, I32, "N: frames"),
    Column("features", F32, "HumanML3D features of the generated body (those of `joints`)", (FRAMES, FEATURE_DIM)),
    Column("root", F32, ROOT_DOC + " (for lifting: the given trajectory)", (FRAMES, ROOT_DIM)),
    Column("joints", F32, "22 SMPL joints in HumanML3D order, canonical frame: the body on the dataset's skeleton",
           (FRAMES, NUM_JOINTS, 3)),
    Column("joints_world", F32, "the joints mapped by the row's canonical_to_world (the room frame for pairs)",
           (FRAMES, NUM_JOINTS, 3)),
    NETWORK_JOINTS,
), key=("sample_id",), since="2.1")

INTERACTION_SAMPLES = TableSchema(MODEL, "interaction_samples", "generated interactions, one per SAMP augmentation "
                                  "row, with that row's chair (python -m pipelines interact)", (
    *BODY_SAMPLES.columns[:4],
    Column("root", F32, ROOT_DOC, (FRAMES, ROOT_DIM)),
    Column("joints", F32, "22 SMPL joints in HumanML3D order, canonical frame: the body on the dataset's skeleton",
           (FRAMES, NUM_JOINTS, 3)),
    Column("joints_world", F32, "the joints mapped by the row's canonical_to_world (the take's floor frame, where "
                                "the chair stands)", (FRAMES, NUM_JOINTS, 3)),
    Column("model_id", STR, "3D-FUTURE model id of the row's chair"),
    Column("object_to_world", F64, "row-major: the chair's raw_model.obj vertices -> world frame, as in the row",
           (4, 4)),
    NETWORK_JOINTS,
), key=("sample_id",), since="2.1")


@dataclass(frozen=True)
class StatsColumn:
    """Normalisation statistics of an array column, over rows of `dim` values."""

    table: str
    column: str
    dim: int


@dataclass(frozen=True)
class DatasetContract:
    """A dataset's tables and the statistics its manifest holds."""

    name: str
    doc: str
    tables: tuple[TableSchema, ...]
    stats: tuple[tuple[str, StatsColumn], ...] = ()

    @property
    def since(self) -> str:
        """The oldest contract version whose builds hold every table as this reader knows it."""
        return max((table.since for table in self.tables), key=version_tuple)

    def table(self, name: str) -> TableSchema:
        for table in self.tables:
            if table.name == name:
                return table
        raise KeyError(f"dataset {self.name!r} has no table {name!r} (has {[t.name for t in self.tables]})")


def _stats(table: TableSchema, column: str) -> tuple[str, StatsColumn]:
    return column, StatsColumn(table.name, column, int(table.column(column).shape[-1]))


DATASETS: dict[str, DatasetContract] = {
    LOCO3DFRONT: DatasetContract(
        LOCO3DFRONT, "Loco-3D-FRONT: locomotion placed collision-free in 3D-FRONT rooms",
        (ROOMS, ROOM_REJECTS, PAIRS, REJECTS), (_stats(PAIRS, "root"), _stats(PAIRS, "features"))),
    SAMPAUG: DatasetContract(
        SAMPAUG, "SAMP augmentation: sitting sub-sequences fitted to 3D-FUTURE chairs",
        (CHAIRS, CHAIR_REJECTS, INTERACTIONS, SAMPAUG_REJECTS),
        (_stats(INTERACTIONS, "features"), _stats(INTERACTIONS, "interaction"))),
    MODEL: DatasetContract(MODEL, "outputs of the model", (NAV_SAMPLES, BODY_SAMPLES, INTERACTION_SAMPLES)),
}
