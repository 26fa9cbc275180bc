"""BVH motion files: read any humanoid BVH as 22 SMPL joints; write the SMPL skeleton.

Reading: the HIERARCHY is parsed in full (any channel order per joint, translation channels on
any joint, End Sites, joint names with spaces such as 3ds Max's ``Bip01 L Thigh``), global
positions come from vectorised forward kinematics, joints are mapped onto the 22 SMPL joints by
a name table (`motion.formats.bvh_skeletons`) or, where none covers the file, by the topology
of its chains (`motion.formats.bvh_mapping`), then scaled to metres, turned y-up and
resampled. A joint's translation channels replace its OFFSET on those axes (so the root's
channels are its absolute position, as Blender and most tools read them).

Writing: the 22-joint SMPL skeleton in HumanML3D order, OFFSETs and root positions in
CENTIMETRES, rotations as intrinsic ``Zrotation Yrotation Xrotation`` Euler angles in degrees
(the CMU/cgspeed layout), leaf joints closed by zero-length End Sites.
"""

from __future__ import annotations

import io
import re
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from motion.errors import MotionInputError
from motion.formats.bvh_mapping import SourceSkeleton, map_by_topology
from motion.formats.bvh_skeletons import SkeletonMatch, map_to_smpl, match_skeleton
from motion.resample import resample_positions
from motion.skeleton import JOINT_NAMES, NUM_JOINTS, PARENTS, RAW_OFFSETS
from motion.skeleton import bone_lengths, target_offsets, target_skeleton_positions

UNIT_SCALES: dict[str, float] = {
    "m": 1.0,
    "cm": 0.01,
    "inch": 0.0254,
    # CMU's ASF files use "length 0.45": one unit is 1/0.45 inch; the cgspeed BVH keep it.
    "cmu": 0.0254 / 0.45,
}
UP_AXES = ("y", "z")
# "auto": a name table, else the topology; "names": name tables only; "topology": always it.
MAPPINGS = ("auto", "names", "topology")
MIN_FRAMES = 2
WRITE_UNITS = "cm"
WRITE_EULER_ORDER = "ZYX"

# Spine+head and left leg: their summed bone lengths measure a skeleton's size for units.
_SIZE_CHAINS = ((0, 3, 6, 9, 12, 15), (0, 1, 4, 7))
_CHANNEL = re.compile(r"^([XYZ])(position|rotation)$", re.IGNORECASE)
_MOTION = re.compile(r"^[ \t]*MOTION[ \t]*$", re.MULTILINE)
_FRAMES = re.compile(r"^\s*Frames:\s*(\S+)\s*$")
_FRAME_TIME = re.compile(r"^\s*Frame\s+Time:\s*(\S+)\s*$")
_ANTIPARALLEL_EPS = 1e-9
# ROOT/JOINT lines: the name is the rest of the line (up to a "{"), spaces included.
_JOINT_LINE = re.compile(r"^([ \t]*(?:ROOT|JOINT)[ \t]+)([^{\n]*?)[ \t]*(?=\{|$)",
                         re.IGNORECASE | re.MULTILINE)
_NAME_SPACE = "\ue000"  # stands for a space inside a name while the text is split into words


@dataclass(frozen=True)
class BVHMotion:
    """A BVH file as 22 SMPL joints.

    Attributes:
        joints: (T, 22, 3) float64 positions in metres, y up, HumanML3D joint order.
        fps: frame rate of ``joints`` (the requested target rate).
        source_fps: the file's frame rate.
        source_joint_names: the file's joint names in hierarchy order (End Sites excluded).
        units: the file's length unit, a key of `UNIT_SCALES`.
        up_axis: the file's up axis, "y" or "z".
        convention: the joint-name table that matched (`bvh_skeletons.NAME_TABLES`), or
            ``"topology"`` where the chains were mapped (`bvh_mapping`).
        path: the file.
        joint_map: SMPL joint -> the source joint (or ``"<joint> End Site"``) it was read from;
            interpolated joints are absent.
        interpolated: SMPL joints the file lacks: interpolated along their chain (spine1..3,
            neck, collars) or, for a toe, estimated from the ankle.
        sides: how left and right were told apart (`SkeletonMatch.sides`).
    """

    joints: np.ndarray
    fps: float
    source_fps: float
    source_joint_names: tuple[str, ...]
    units: str
    up_axis: str
    convention: str
    path: Path
    joint_map: dict[str, str] = field(default_factory=dict)
    interpolated: tuple[str, ...] = ()
    sides: str = "names"


@dataclass(frozen=True)
class _Hierarchy:
    names: list[str]
    parents: list[int]
    offsets: np.ndarray  # (J, 3)
    channels: list[list[tuple[str, str]]]  # per joint: (axis, "position"|"rotation") in order
    end_sites: list[tuple[int, np.ndarray]]  # (joint, OFFSET) of each End Site


@dataclass(frozen=True)
class _Parsed:
    hierarchy: _Hierarchy
    frame_time: float
    values: np.ndarray  # (F, C) channel values in file order


class _Tokens:
    """A cursor over the HIERARCHY tokens that reports errors against the file."""

    def __init__(self, text: str, path: Path) -> None:
        self.items = text.split()
        self.pos = 0
        self.path = path

    def fail(self, reason: str) -> MotionInputError:
        return MotionInputError(self.path, f"HIERARCHY: {reason}", kind="bad_hierarchy")

    def next(self, what: str) -> str:
        if self.pos >= len(self.items):
            raise self.fail(f"ended early, expected {what}")
        self.pos += 1
        return self.items[self.pos - 1]

    def expect(self, word: str) -> None:
        got = self.next(f"'{word}'")
        if got.upper() != word.upper():
            raise self.fail(f"expected '{word}', got '{got}'")

    def number(self, what: str) -> float:
        got = self.next(what)
        try:
            value = float(got)
        except ValueError:
            raise self.fail(f"expected a number for {what}, got '{got}'") from None
        if not np.isfinite(value):
            raise self.fail(f"non-finite {what}: '{got}'")
        return value


def _parse_joint(tokens: _Tokens, name: str, parent: int, out: dict[str, list]) -> None:
    """Parse one ``{ ... }`` joint block (after ``ROOT/JOINT name``) into ``out``."""
    index = len(out["names"])
    out["names"].append(name)
    out["parents"].append(parent)
    out["offsets"].append(np.zeros(3))
    out["channels"].append([])
    tokens.expect("{")
    while True:
        word = tokens.next("OFFSET, CHANNELS, JOINT, End Site or '}'")
        key = word.upper()
        if key == "}":
            return
        if key == "OFFSET":
            out["offsets"][index] = np.array([tokens.number(f"OFFSET of {name}") for _ in range(3)])
        elif key == "CHANNELS":
            count = tokens.number(f"channel count of {name}")
            if count != int(count) or not 0 <= count <= 6:
                raise tokens.fail(f"bad channel count {count} for {name}")
            for _ in range(int(count)):
                channel = tokens.next(f"a channel name of {name}")
                match = _CHANNEL.match(channel)
                if match is None:
                    raise tokens.fail(f"unknown channel '{channel}' of {name}")
                out["channels"][index].append((match.group(1).upper(), match.group(2).lower()))
        elif key == "JOINT":
            _parse_joint(tokens, _joint_name(tokens), index, out)
        elif key == "END":
            tokens.expect("Site")
            tokens.expect("{")
            tokens.expect("OFFSET")
            offset = np.array([tokens.number(f"End Site OFFSET under {name}") for _ in range(3)])
            out["end_sites"].append((index, offset))
            tokens.expect("}")
        else:
            raise tokens.fail(f"unexpected '{word}' in joint {name}")


def _joint_name(tokens: _Tokens) -> str:
    return tokens.next("a joint name").replace(_NAME_SPACE, " ")


def _parse_hierarchy(text: str, path: Path) -> _Hierarchy:
    text = _JOINT_LINE.sub(
        lambda m: m.group(1) + re.sub(r"[ \t]+", _NAME_SPACE, m.group(2)), text)
    tokens = _Tokens(text, path)
    tokens.expect("HIERARCHY")
    tokens.expect("ROOT")
    out: dict[str, list] = {"names": [], "parents": [], "offsets": [], "channels": [],
                            "end_sites": []}
    _parse_joint(tokens, _joint_name(tokens), -1, out)
    if tokens.pos != len(tokens.items):
        raise tokens.fail(f"unexpected '{tokens.items[tokens.pos]}' after the root joint")
    return _Hierarchy(out["names"], out["parents"], np.array(out["offsets"]), out["channels"],
                      out["end_sites"])


def _parse_motion(
    text: str, num_channels: int, path: Path, first_line: int
) -> tuple[float, np.ndarray]:
    """Frame time and (F, C) channel values of the MOTION text starting at file line
    ``first_line``."""
    rows = [(n, line) for n, line in enumerate(text.splitlines(), first_line) if line.strip()]
    frames = _FRAMES.match(rows[0][1]) if rows else None
    frame_time = _FRAME_TIME.match(rows[1][1]) if len(rows) > 1 else None
    if frames is None or frame_time is None:
        raise MotionInputError(path, "MOTION: expected 'Frames:' and 'Frame Time:' lines",
                               kind="bad_motion")
    try:
        num_frames, dt = int(frames.group(1)), float(frame_time.group(1))
    except ValueError:
        raise MotionInputError(path, "MOTION: non-numeric Frames or Frame Time",
                               kind="bad_motion") from None
    if not np.isfinite(dt) or dt <= 0:
        raise MotionInputError(path, f"MOTION: Frame Time must be positive, got {dt}",
                               kind="bad_motion")
    data = rows[2:]
    if len(data) != num_frames:
        truncated = len(data) < num_frames
        raise MotionInputError(
            path,
            f"MOTION: {'truncated' if truncated else 'extra data lines'}: "
            f"'Frames: {num_frames}' but {len(data)} data lines",
            kind="truncated" if truncated else "bad_motion",
        )
    fields = [line.split() for _, line in data]
    for (number, _), row in zip(data, fields):
        if len(row) != num_channels:
            raise MotionInputError(
                path, f"line {number}: {len(row)} values, expected {num_channels}",
                kind="bad_motion",
            )
    try:
        values = np.array(fields, dtype=np.float64).reshape(num_frames, num_channels)
    except ValueError:
        number = next(n for (n, _), row in zip(data, fields) if not _all_numeric(row))
        raise MotionInputError(path, f"line {number}: non-numeric value",
                               kind="bad_motion") from None
    bad = ~np.isfinite(values).all(axis=1)
    if bad.any():
        number = data[int(np.flatnonzero(bad)[0])][0]
        raise MotionInputError(path, f"line {number}: NaN or infinite value", kind="non_finite")
    return dt, values


def _all_numeric(row: list[str]) -> bool:
    try:
        [float(v) for v in row]
    except ValueError:
        return False
    return True


def _parse_file(path: Path) -> _Parsed:
    try:
        text = path.read_text(encoding="utf-8", errors="strict")
    except (OSError, UnicodeDecodeError) as error:
        raise MotionInputError(path, f"cannot read: {error}", kind="unreadable") from None
    parts = _MOTION.split(text, maxsplit=1)
    if len(parts) != 2:
        raise MotionInputError(path, "no MOTION section", kind="bad_motion")
    hierarchy = _parse_hierarchy(parts[0], path)
    num_channels = sum(len(c) for c in hierarchy.channels)
    first_line = parts[0].count("\n") + 1
    frame_time, values = _parse_motion(parts[1], num_channels, path, first_line)
    return _Parsed(hierarchy, frame_time, values)


def _euler_matrices(axes: list[str], angles_deg: list[np.ndarray], num_frames: int) -> np.ndarray:
    """(F, 3, 3) product of elemental rotations in channel order (BVH: intrinsic, first listed
    applied outermost). numpy instead of scipy's from_euler: several times faster here."""
    result = np.broadcast_to(np.eye(3), (num_frames, 3, 3))
    for axis, angle in zip(axes, angles_deg):
        radians = np.radians(angle)
        c, s = np.cos(radians), np.sin(radians)
        i, k = [(1, 2), (2, 0), (0, 1)]["XYZ".index(axis)]
        elemental = np.zeros((num_frames, 3, 3))
        elemental[:, "XYZ".index(axis), "XYZ".index(axis)] = 1.0
        elemental[:, i, i] = c
        elemental[:, k, k] = c
        elemental[:, i, k] = -s
        elemental[:, k, i] = s
        result = result @ elemental
    return result


def _forward_kinematics(hierarchy: _Hierarchy, values: np.ndarray
                        ) -> tuple[np.ndarray, np.ndarray]:
    """Global positions (F, J + E, 3) of the joints then the End Sites, in file units and
    axes, and the joints' global rotations (F, J, 3, 3)."""
    num_frames = values.shape[0]
    num_joints = len(hierarchy.names)
    positions = np.empty((num_frames, num_joints, 3))
    rotations = np.empty((num_frames, num_joints, 3, 3))
    column = 0
    for j, channels in enumerate(hierarchy.channels):
        translation = np.repeat(hierarchy.offsets[j][None], num_frames, axis=0)
        axes, angles = [], []
        for axis, kind in channels:
            if kind == "position":
                translation[:, "XYZ".index(axis)] = values[:, column]
            else:
                axes.append(axis)
                angles.append(values[:, column])
            column += 1
        local = _euler_matrices(axes, angles, num_frames)
        parent = hierarchy.parents[j]
        if parent < 0:
            rotations[:, j] = local
            positions[:, j] = translation
        else:
            rotations[:, j] = rotations[:, parent] @ local
            positions[:, j] = positions[:, parent] + np.einsum(
                "fab,fb->fa", rotations[:, parent], translation
            )
    if hierarchy.end_sites:
        ends = [positions[:, j] + rotations[:, j] @ offset for j, offset in hierarchy.end_sites]
        positions = np.concatenate([positions, np.stack(ends, axis=1)], axis=1)
    return positions, rotations


def _source_skeleton(hierarchy: _Hierarchy) -> SourceSkeleton:
    """The joints then the End Sites, with their rest-pose positions (OFFSETs only)."""
    names = list(hierarchy.names) + [f"{hierarchy.names[j]} End Site"
                                     for j, _ in hierarchy.end_sites]
    parents = list(hierarchy.parents) + [j for j, _ in hierarchy.end_sites]
    offsets = np.concatenate([hierarchy.offsets, np.reshape(
        [offset for _, offset in hierarchy.end_sites], (-1, 3))])
    rest = np.zeros((len(names), 3))
    for j, parent in enumerate(parents):
        if parent >= 0:
            rest[j] = rest[parent] + offsets[j]
    return SourceSkeleton(tuple(names), np.array(parents), rest, len(hierarchy.names))


def _match(skeleton: SourceSkeleton, positions: np.ndarray, mapping: str,
           path: Path) -> SkeletonMatch:
    if mapping == "topology":
        return map_by_topology(skeleton, positions, path)
    try:
        return match_skeleton(list(skeleton.names[: skeleton.num_joints]), path)
    except MotionInputError:
        if mapping == "names":
            raise
    return map_by_topology(skeleton, positions, path)


def _size(smpl_joints: np.ndarray) -> float:
    lengths = bone_lengths(smpl_joints)
    return float(sum(lengths[..., list(chain[1:])].sum() for chain in _SIZE_CHAINS))


@lru_cache(maxsize=1)
def _target_size() -> float:
    return _size(target_skeleton_positions())


def detect_units(rest_smpl_joints: np.ndarray) -> str:
    """The unit (key of `UNIT_SCALES`) that gives the rest skeleton a human size.

    The size is the summed spine+head and left-leg bone lengths; the unit whose scaled size is
    closest (in log ratio) to HumanML3D's target skeleton wins.
    """
    size = _size(rest_smpl_joints)
    if not size > 0:
        raise ValueError("degenerate skeleton: zero size")
    return min(UNIT_SCALES, key=lambda u: abs(np.log(size * UNIT_SCALES[u] / _target_size())))


def detect_up_axis(smpl_joints: np.ndarray) -> str | None:
    """"y" or "z": the axis the mean ankles-to-head direction points along; None if neither."""
    body = smpl_joints[:, 15] - 0.5 * (smpl_joints[:, 7] + smpl_joints[:, 8])
    direction = body.mean(axis=0)
    axis = int(np.argmax(np.abs(direction)))
    if direction[axis] <= 0 or axis == 0:
        return None
    return "xyz"[axis]


def _to_y_up(joints: np.ndarray, up_axis: str) -> np.ndarray:
    if up_axis == "y":
        return joints
    # Rotate -90 degrees about x: z-up becomes y-up and -y (Blender's forward) becomes +z.
    return np.stack([joints[..., 0], joints[..., 2], -joints[..., 1]], axis=-1)


def read_bvh(
    path: Path,
    target_fps: float = 20.0,
    *,
    units: str | None = None,
    up_axis: str | None = None,
    mapping: str = "auto",
) -> BVHMotion:
    """Read a humanoid BVH file as 22 SMPL joints in metres, y up, at ``target_fps``.

    Args:
        path: the .bvh file.
        target_fps: frame rate of the returned joints (linear resampling of positions).
        units: override the detected length unit (a key of `UNIT_SCALES`).
        up_axis: override the detected up axis ("y" or "z").
        mapping: how joints are found (`MAPPINGS`): "auto" (a name table, else the topology),
            "names" (name tables only) or "topology" (the chains, whatever the names).

    Raises:
        MotionInputError: unreadable or malformed file, truncated or non-finite motion, fewer
            than `MIN_FRAMES` frames, a skeleton without two legs, two arms or a head (kind
            "unknown_skeleton"; the message says which), undeterminable up axis.
    """
    path = Path(path)
    if units is not None and units not in UNIT_SCALES:
        raise ValueError(f"units must be one of {sorted(UNIT_SCALES)}, got {units!r}")
    if up_axis is not None and up_axis not in UP_AXES:
        raise ValueError(f"up_axis must be one of {UP_AXES}, got {up_axis!r}")
    if mapping not in MAPPINGS:
        raise ValueError(f"mapping must be one of {MAPPINGS}, got {mapping!r}")
    parsed = _parse_file(path)
    hierarchy = parsed.hierarchy
    if parsed.values.shape[0] < MIN_FRAMES:
        raise MotionInputError(
            path, f"{parsed.values.shape[0]} frames; need at least {MIN_FRAMES}", kind="too_short"
        )
    skeleton = _source_skeleton(hierarchy)
    positions, rotations = _forward_kinematics(hierarchy, parsed.values)
    match = _match(skeleton, positions, mapping, path)
    smpl = map_to_smpl(positions, match, rotations)
    if units is None:
        try:
            units = detect_units(map_to_smpl(skeleton.rest[None], match))
        except ValueError as error:
            raise MotionInputError(path, str(error), kind="bad_hierarchy") from None
    if up_axis is None:
        up_axis = detect_up_axis(smpl)
        if up_axis is None:
            raise MotionInputError(path, "cannot tell the up axis: the body is neither y- nor "
                                   "z-up on average", kind="bad_orientation")
    joints = _to_y_up(smpl * UNIT_SCALES[units], up_axis)
    source_fps = 1.0 / parsed.frame_time
    return BVHMotion(
        joints=resample_positions(joints, source_fps, target_fps),
        fps=float(target_fps),
        source_fps=source_fps,
        source_joint_names=tuple(hierarchy.names),
        units=units,
        up_axis=up_axis,
        convention=match.convention,
        path=path,
        joint_map={JOINT_NAMES[j]: skeleton.names[i]
                   for j, i in enumerate(match.source_index) if i >= 0},
        interpolated=match.interpolated,
        sides=match.sides,
    )


_CHILDREN: list[list[int]] = [
    [c for c in range(NUM_JOINTS) if PARENTS[c] == j] for j in range(NUM_JOINTS)
]


def _write_joint(out: io.StringIO, j: int, offsets_cm: np.ndarray, depth: int,
                 order: list[int]) -> None:
    """Write joint j's block; append the joints in file (depth-first) order to ``order``."""
    order.append(j)
    pad = "\t" * depth
    keyword = "ROOT" if j == 0 else "JOINT"
    channels = "6 Xposition Yposition Zposition" if j == 0 else "3"
    rotation_channels = " ".join(f"{axis}rotation" for axis in WRITE_EULER_ORDER)
    out.write(f"{pad}{keyword} {JOINT_NAMES[j]}\n{pad}{{\n")
    out.write(f"{pad}\tOFFSET {' '.join(f'{v:.6f}' for v in offsets_cm[j])}\n")
    out.write(f"{pad}\tCHANNELS {channels} {rotation_channels}\n")
    for child in _CHILDREN[j]:
        _write_joint(out, child, offsets_cm, depth + 1, order)
    if not _CHILDREN[j]:
        out.write(f"{pad}\tEnd Site\n{pad}\t{{\n{pad}\t\tOFFSET 0.000000 0.000000 0.000000\n"
                  f"{pad}\t}}\n")
    out.write(f"{pad}}}\n")


def write_bvh(
    path: Path,
    local_rotations: np.ndarray,
    root_positions: np.ndarray,
    fps: float,
    offsets: np.ndarray | None = None,
) -> None:
    """Write the 22-joint SMPL skeleton as BVH (centimetres, ZYX Euler degrees).

    Args:
        path: output file.
        local_rotations: (T, 22, 3, 3) rotations of each joint relative to its parent; entry 0
            is the global root rotation (as `motion.skeleton.forward_kinematics` takes them).
        root_positions: (T, 3) pelvis positions in metres.
        fps: frame rate.
        offsets: (22, 3) rest offsets in metres (default `motion.skeleton.target_offsets()`).
    """
    local_rotations = np.asarray(local_rotations, dtype=np.float64)
    root_positions = np.asarray(root_positions, dtype=np.float64)
    offsets = target_offsets() if offsets is None else np.asarray(offsets, dtype=np.float64)
    num_frames = local_rotations.shape[0]
    if (local_rotations.shape != (num_frames, NUM_JOINTS, 3, 3)
            or root_positions.shape != (num_frames, 3)):
        raise ValueError(f"expected (T, 22, 3, 3) rotations and (T, 3) root positions, got "
                         f"{local_rotations.shape} and {root_positions.shape}")
    if offsets.shape != (NUM_JOINTS, 3):
        raise ValueError(f"expected (22, 3) offsets, got {offsets.shape}")
    if not (np.isfinite(local_rotations).all() and np.isfinite(root_positions).all()
            and np.isfinite(offsets).all()) or fps <= 0:
        raise ValueError("rotations, positions and offsets must be finite and fps positive")
    scale = 1.0 / UNIT_SCALES[WRITE_UNITS]
    out = io.StringIO()
    out.write("HIERARCHY\n")
    order: list[int] = []
    _write_joint(out, 0, offsets * scale, 0, order)
    out.write(f"MOTION\nFrames: {num_frames}\nFrame Time: {1.0 / fps:.8f}\n")
    euler = Rotation.from_matrix(local_rotations[:, order].reshape(-1, 3, 3)).as_euler(
        WRITE_EULER_ORDER, degrees=True
    )
    frames = np.concatenate([root_positions * scale, euler.reshape(num_frames, -1)], axis=1)
    np.savetxt(out, frames, fmt="%.6f")
    Path(path).write_text(out.getvalue())


def _shortest_arc(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(T, 3, 3) rotations taking directions a (T, 3) onto b (T, 3) by the smallest angle."""
    a = a / np.linalg.norm(a, axis=-1, keepdims=True)
    b_norm = np.linalg.norm(b, axis=-1, keepdims=True)
    b = np.divide(b, b_norm, out=np.zeros_like(b), where=b_norm > 0)
    cross = np.cross(a, b)
    sin = np.linalg.norm(cross, axis=-1)
    angle = np.arctan2(sin, np.einsum("ta,ta->t", a, b))
    # Antiparallel (or zero-length) targets: any axis perpendicular to a.
    helper = np.where(np.abs(a[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    perpendicular = np.cross(a, helper)
    axis = np.where((sin > _ANTIPARALLEL_EPS)[:, None], cross, perpendicular)
    axis /= np.linalg.norm(axis, axis=-1, keepdims=True)
    return Rotation.from_rotvec(axis * angle[:, None]).as_matrix()


def _kabsch(rest: np.ndarray, observed: np.ndarray) -> np.ndarray:
    """(T, 3, 3) rotations R minimising sum_k |R rest_k - observed_tk|^2.

    Args:
        rest: (K, 3) rest vectors; observed: (T, K, 3) their observed counterparts.
    """
    covariance = np.einsum("tka,kb->tab", observed, rest)
    u, _, vt = np.linalg.svd(covariance)
    sign = np.sign(np.linalg.det(u @ vt))
    u[:, :, 2] *= sign[:, None]
    return u @ vt


# Joints with several children: (left child, right child, primary child) define their frame.
_BRANCHES: dict[int, tuple[int, int, int]] = {0: (1, 2, 3), 9: (13, 14, 12)}


def fit_offsets(joints: np.ndarray) -> np.ndarray:
    """Rest offsets (22, 3) that let the BVH skeleton reproduce ``joints`` (T, 22, 3).

    Bone lengths are the clip's mean; single-child bones point along HumanML3D's raw offset
    directions; the children of the pelvis and of spine3 keep the clip's mean layout in a frame
    built from their left-right and primary children, so a rigid pelvis and chest (any
    angles) are reproduced exactly.
    """
    joints = np.asarray(joints, dtype=np.float64)
    lengths = bone_lengths(joints).mean(axis=0)
    offsets = RAW_OFFSETS * lengths[:, None]
    for j, (left, right, primary) in _BRANCHES.items():
        x = joints[:, left] - joints[:, right]
        x /= np.linalg.norm(x, axis=-1, keepdims=True)
        y = joints[:, primary] - joints[:, j]
        y -= np.einsum("ta,ta->t", y, x)[:, None] * x
        y /= np.linalg.norm(y, axis=-1, keepdims=True)
        basis = np.stack([x, y, np.cross(x, y)], axis=-1)  # columns: the branch frame
        for child in (left, right, primary):
            local = np.einsum("tba,tb->ta", basis, joints[:, child] - joints[:, j]).mean(axis=0)
            offsets[child] = local / np.linalg.norm(local) * lengths[child]
    return offsets


def solve_local_rotations(joints: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """Local rotations (T, 22, 3, 3) whose forward kinematics with ``offsets`` fit ``joints``.

    Branching joints take the best-fit (Kabsch) rotation of their children's offsets; single-
    child joints the smallest swing of the parent's frame onto their bone; leaves no rotation.
    """
    joints = np.asarray(joints, dtype=np.float64)
    num_frames = joints.shape[0]
    global_rot = np.empty((num_frames, NUM_JOINTS, 3, 3))
    for j in range(NUM_JOINTS):  # parents precede children in HumanML3D order
        parent_rot = (np.broadcast_to(np.eye(3), (num_frames, 3, 3)) if j == 0
                      else global_rot[:, PARENTS[j]])
        kids = _CHILDREN[j]
        if len(kids) > 1:
            global_rot[:, j] = _kabsch(offsets[kids], joints[:, kids] - joints[:, j : j + 1])
        elif kids:
            rest = np.einsum("tab,b->ta", parent_rot, offsets[kids[0]])
            global_rot[:, j] = _shortest_arc(rest, joints[:, kids[0]] - joints[:, j]) @ parent_rot
        else:
            global_rot[:, j] = parent_rot
    local = global_rot.copy()
    local[:, 1:] = np.swapaxes(global_rot[:, PARENTS[1:]], -1, -2) @ global_rot[:, 1:]
    return local


def write_bvh_from_joints(
    path: Path, joints: np.ndarray, fps: float, offsets: np.ndarray | None = None
) -> None:
    """Write joint positions (T, 22, 3, metres) as an SMPL-skeleton BVH.

    Args:
        path: output file.
        joints: (T, 22, 3) positions in HumanML3D order.
        fps: frame rate.
        offsets: (22, 3) rest offsets; default `fit_offsets(joints)`, which reproduces any
            skeleton with constant bone lengths and a rigid pelvis and chest.
    """
    joints = np.asarray(joints, dtype=np.float64)
    if joints.ndim != 3 or joints.shape[1:] != (NUM_JOINTS, 3) or not np.isfinite(joints).all():
        raise ValueError(f"expected finite (T, 22, 3) joints, got shape {joints.shape}")
    offsets = fit_offsets(joints) if offsets is None else np.asarray(offsets, dtype=np.float64)
    write_bvh(path, solve_local_rotations(joints, offsets), joints[:, 0], fps, offsets)
