"""BVH files as people have them: renamed, reduced, extended, rescaled, z-up, resampled.

Every fixture starts as a synthesized walk written by the project's writer (`write_bvh`, the
22-joint SMPL skeleton in centimetres). `_Bvh` below then edits the file exactly: it renames
joints, removes a joint whose rotation is constant (its children take over its offset and
rotation), re-parents onto a sibling, inserts joints and adds leaf joints with no rotation,
turns a joint's rest frame (another rest pose, same motion), rescales and turns the file z-up.
So the joints a file keeps follow the original positions to the printed precision, and the
reader must recover them: left/right kept, y up, heights within 2 cm.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation, Slerp

from motion.errors import MotionInputError
from motion.formats.bvh import UNIT_SCALES, read_bvh, write_bvh
from motion.formats.bvh_mapping import parse_joint_name
from motion.skeleton import JOINT_INDEX, JOINT_NAMES, forward_kinematics

J = JOINT_INDEX
TOLERANCE = 0.02  # metres
NUM_FRAMES = 41  # 2 s at 20 fps: whole frames at 30, 60 and 120 fps too
_Z_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])  # y-up -> z-up file axes
_SIDES = (("left", "Left", "L"), ("right", "Right", "R"))


@dataclass
class _Joint:
    name: str
    parent: str | None
    offset: np.ndarray
    rotation: np.ndarray  # (F, 3, 3) local rotation
    order: str = "ZYX"  # rotation channels, "" for none (the rotation is then the identity)
    position: np.ndarray | None = None  # (F, 3) translation channels
    end_site: np.ndarray | None = None


class _Bvh:
    """A BVH file as editable joints (file units and axes)."""

    def __init__(self, joints: list[_Joint], fps: float) -> None:
        self.joints = joints
        self.fps = fps

    @classmethod
    def parse(cls, text: str) -> _Bvh:
        """The writer's layout: one keyword per line, the root with 6 channels."""
        head, motion = text.split("MOTION\n")
        joints: list[_Joint] = []
        channels: dict[str, list[str]] = {}
        stack: list[str] = []
        in_end_site = False
        for line in head.splitlines():
            words = line.split()
            if words[0] in ("ROOT", "JOINT"):
                name = " ".join(words[1:])
                joints.append(_Joint(name, stack[-1] if stack else None, np.zeros(3), np.eye(3)))
            elif words[0] == "End":
                in_end_site = True
            elif words[0] == "{" and not in_end_site:
                stack.append(joints[-1].name)
            elif words[0] == "}":
                if in_end_site:
                    in_end_site = False
                else:
                    stack.pop()
            elif words[0] == "OFFSET":
                joint = next(j for j in joints if j.name == stack[-1])
                offset = np.array([float(v) for v in words[1:]])
                if in_end_site:
                    joint.end_site = offset
                else:
                    joint.offset = offset
            elif words[0] == "CHANNELS":
                channels[stack[-1]] = words[2:]
        rows = motion.splitlines()
        values = np.array([[float(v) for v in row.split()] for row in rows[2:]])
        column = 0
        for joint in joints:
            names = channels[joint.name]
            block = values[:, column: column + len(names)]
            column += len(names)
            rotations = [(n[0], k) for k, n in enumerate(names) if n.endswith("rotation")]
            joint.order = "".join(axis for axis, _ in rotations)
            joint.rotation = Rotation.from_euler(
                joint.order, block[:, [k for _, k in rotations]], degrees=True).as_matrix()
            if any(n.endswith("position") for n in names):
                joint.position = block[:, :3]
        return cls(joints, 1.0 / float(rows[1].split()[-1]))

    def __getitem__(self, name: str) -> _Joint:
        return next(j for j in self.joints if j.name == name)

    def __contains__(self, name: str) -> bool:
        return any(j.name == name for j in self.joints)

    def children(self, name: str) -> list[_Joint]:
        return [j for j in self.joints if j.parent == name]

    @property
    def num_frames(self) -> int:
        return len(self.joints[0].rotation)

    def text(self) -> str:
        lines = ["HIERARCHY"]
        columns: list[np.ndarray] = []

        def emit(joint: _Joint, pad: str) -> None:
            lines.append(f"{pad}{'JOINT' if joint.parent else 'ROOT'} {joint.name}")
            lines.append(pad + "{")
            lines.append(f"{pad}\tOFFSET {' '.join(f'{v:.6f}' for v in joint.offset)}")
            names = [f"{a}position" for a in "XYZ" if joint.position is not None]
            names += [f"{a}rotation" for a in joint.order]
            lines.append(f"{pad}\tCHANNELS {len(names)} {' '.join(names)}".rstrip())
            if joint.position is not None:
                columns.append(joint.position)
            if joint.order:
                columns.append(Rotation.from_matrix(joint.rotation).as_euler(
                    joint.order, degrees=True))
            for child in self.children(joint.name):
                emit(child, pad + "\t")
            if joint.end_site is not None:
                lines.extend([f"{pad}\tEnd Site", pad + "\t{",
                              f"{pad}\t\tOFFSET {' '.join(f'{v:.6f}' for v in joint.end_site)}",
                              pad + "\t}"])
            lines.append(pad + "}")

        emit(next(j for j in self.joints if j.parent is None), "")
        values = np.concatenate(columns, axis=1)
        lines += ["MOTION", f"Frames: {len(values)}", f"Frame Time: {1.0 / self.fps:.10f}"]
        lines += [" ".join(f"{v:.6f}" for v in row) for row in values]
        return "\n".join(lines) + "\n"

    # --- edits -------------------------------------------------------------------------

    def rename(self, names: dict[str, str]) -> None:
        for joint in self.joints:
            joint.name = names.get(joint.name, joint.name)
            joint.parent = names.get(joint.parent, joint.parent) if joint.parent else None

    def _constant_rotation(self, name: str) -> np.ndarray:
        joint = self[name]
        assert joint.position is None and np.allclose(joint.rotation, joint.rotation[0], atol=1e-6)
        return joint.rotation[0]

    def remove(self, name: str) -> None:
        """Drop a joint of constant rotation; its children keep their global motion."""
        joint, rotation = self[name], self._constant_rotation(name)
        for child in self.children(name):
            child.offset = joint.offset + rotation @ child.offset
            child.rotation = rotation @ child.rotation
            child.parent = joint.parent
        self.joints.remove(joint)

    def reparent(self, name: str, sibling: str) -> None:
        """Hang a joint on its sibling (of constant rotation), keeping its global motion."""
        joint, host = self[name], self[sibling]
        assert joint.parent == host.parent
        rotation = self._constant_rotation(sibling)
        joint.offset = rotation.T @ (joint.offset - host.offset)
        joint.rotation = rotation.T @ joint.rotation
        joint.parent = sibling

    def insert(self, name: str, parent: str | None, children: list[str],
               offset: np.ndarray | None = None, order: str = "ZYX") -> None:
        """A joint with no rotation between ``parent`` and some of its children."""
        offset = np.zeros(3) if offset is None else np.asarray(offset, dtype=float)
        new = _Joint(name, parent, offset, np.broadcast_to(np.eye(3), (self.num_frames, 3, 3)),
                     order)
        for child in children:
            assert self[child].parent == parent
            self[child].offset = self[child].offset - offset
            self[child].parent = name
        self.joints.insert(self.joints.index(self[children[0]]), new)

    def split(self, child: str, name: str, fraction: float = 0.5) -> None:
        """An in-chain joint (a roll bone) on the bone to ``child``."""
        self.insert(name, self[child].parent, [child], fraction * self[child].offset)

    def add_leaf(self, parent: str, name: str, offset: np.ndarray) -> None:
        """A joint with no rotation and an End Site: a finger, toe tip, twist or end bone."""
        offset = np.asarray(offset, dtype=float)
        self[parent].end_site = None
        self.joints.append(_Joint(name, parent, offset,
                                  np.broadcast_to(np.eye(3), (self.num_frames, 3, 3)),
                                  end_site=0.5 * offset))

    def truncate(self, name: str, keep_end_site: bool) -> None:
        """Drop a leaf joint; its parent ends in an End Site at it (or at the parent)."""
        joint = self[name]
        assert not self.children(name)
        self[joint.parent].end_site = joint.offset if keep_end_site else np.zeros(3)
        self.joints.remove(joint)

    def delete(self, name: str) -> None:
        """Drop a joint and everything below it."""
        for child in self.children(name):
            self.delete(child.name)
        self.joints.remove(self[name])

    def move_first(self, name: str) -> None:
        """Write a joint before its siblings."""
        joint = self[name]
        self.joints.remove(joint)
        self.joints.insert(0, joint)

    def rebase(self, name: str, turn: np.ndarray) -> None:
        """Turn a joint's rest frame: its children's offsets turn, the motion stays."""
        joint = self[name]
        joint.rotation = joint.rotation @ turn.T
        for child in self.children(name):
            child.offset = turn @ child.offset
            child.rotation = turn @ child.rotation
        if joint.end_site is not None:
            joint.end_site = turn @ joint.end_site

    def scale(self, factor: float) -> None:
        for joint in self.joints:
            joint.offset = joint.offset * factor
            if joint.position is not None:
                joint.position = joint.position * factor
            if joint.end_site is not None:
                joint.end_site = joint.end_site * factor

    def to_z_up(self) -> None:
        for joint in self.joints:
            joint.offset = _Z_UP @ joint.offset
            joint.rotation = _Z_UP @ joint.rotation @ _Z_UP.T
            if joint.position is not None:
                joint.position = joint.position @ _Z_UP.T
            if joint.end_site is not None:
                joint.end_site = _Z_UP @ joint.end_site

    def set_order(self, order: str) -> None:
        for joint in self.joints:
            if joint.order:
                joint.order = order


# --- the source walk --------------------------------------------------------------------------


@lru_cache(maxsize=1)
def _walk() -> tuple[np.ndarray, np.ndarray]:
    from motion.synth import synthesize_locomotion

    clip = synthesize_locomotion("bvh_variants", seed=3)
    return clip.local_rotations[:NUM_FRAMES], clip.root_positions[:NUM_FRAMES]


def _source(tmp_path: Path, rigid: tuple[str, ...] = (), fps: float = 20.0
            ) -> tuple[_Bvh, np.ndarray]:
    """The walk as written by `write_bvh` at ``fps`` and its joints at 20 fps; the ``rigid``
    joints keep their first-frame rotation (so that a file may leave them out)."""
    local, root = (a.copy() for a in _walk())
    for name in rigid:
        local[:, J[name]] = local[0, J[name]]
    joints = forward_kinematics(local, root)
    factor = fps / 20.0
    if factor != 1.0:
        times = np.arange(len(root))
        fine = np.arange(round((len(root) - 1) * factor) + 1) / factor
        local = np.stack([Slerp(times, Rotation.from_matrix(local[:, j]))(fine).as_matrix()
                          for j in range(local.shape[1])], axis=1)
        root = np.stack([np.interp(fine, times, root[:, k]) for k in range(3)], axis=-1)
    path = tmp_path / "written.bvh"
    write_bvh(path, local, root, fps)
    return _Bvh.parse(path.read_text()), joints


def _names(center: dict[str, str], limbs: dict[str, str], side_word: int, pattern: str
           ) -> dict[str, str]:
    """SMPL joint -> a style's name; ``pattern`` formats (side word, limb name)."""
    names = dict(center)
    for smpl_side, *words in _SIDES:
        for limb, name in limbs.items():
            names[f"{smpl_side}_{limb}"] = pattern.format(words[side_word], name)
    return names


MIXAMO = _names(
    {"pelvis": "Hips", "spine1": "Spine", "spine2": "Spine1", "spine3": "Spine2",
     "neck": "Neck", "head": "Head"},
    {"hip": "UpLeg", "knee": "Leg", "ankle": "Foot", "foot": "ToeBase", "collar": "Shoulder",
     "shoulder": "Arm", "elbow": "ForeArm", "wrist": "Hand"}, 0, "{}{}")
BIPED = _names(
    {"pelvis": "Bip01", "spine1": "Bip01 Spine1", "spine2": "Bip01 Spine2",
     "spine3": "Bip01 Spine3", "neck": "Bip01 Neck", "head": "Bip01 Head"},
    {"hip": "Thigh", "knee": "Calf", "ankle": "Foot", "foot": "Toe0", "collar": "Clavicle",
     "shoulder": "UpperArm", "elbow": "Forearm", "wrist": "Hand"}, 1, "Bip01 {} {}")


def _prefixed(names: dict[str, str], prefix: str) -> dict[str, str]:
    return {k: prefix + v for k, v in names.items()}


def _add_fingers(bvh: _Bvh, hand: str, names: list[str], links: int = 3) -> None:
    """Five fingers of ``links`` joints each along the hand's bone, spread forwards."""
    along = bvh[hand].offset / np.linalg.norm(bvh[hand].offset)
    for k, finger in enumerate(names):
        parent = hand
        for link in range(links):
            name = finger.format(link + 1)
            step = 8.0 * along + (k - 2) * np.array([0.0, 0.0, 1.5]) if link == 0 else 3.0 * along
            bvh.add_leaf(parent, name, step)
            parent = name


def _arms_out(bvh: _Bvh, shoulder: str, elbow: str, wrist: str, side: float, degrees: float
              ) -> None:
    """Rest pose with the arm raised ``degrees`` from hanging (90: T-pose, 45: A-pose)."""
    turn = Rotation.from_rotvec([0.0, 0.0, side * np.radians(degrees)]).as_matrix()
    for name in (shoulder, elbow, wrist):
        bvh.rebase(name, turn)


# --- the cases -----------------------------------------------------------------------------------


@dataclass(frozen=True)
class Case:
    bvh: _Bvh
    joints: np.ndarray  # the original (T, 22, 3) at 20 fps, metres, y up
    convention: str
    units: str
    up_axis: str
    interpolated: tuple[str, ...] = ()
    sides: str = "names"


def _mixamo_fingers(tmp_path: Path) -> Case:
    """Mixamo names, fingers, toe and head ends, ZXY channels: the mixamo table."""
    bvh, joints = _source(tmp_path)
    bvh.rename(_prefixed(MIXAMO, "mixamorig:"))
    for _, side, _ in _SIDES:
        _add_fingers(bvh, f"mixamorig:{side}Hand",
                     [f"mixamorig:{side}Hand{f}{{}}" for f in
                      ("Thumb", "Index", "Middle", "Ring", "Pinky")])
        bvh.add_leaf(f"mixamorig:{side}ToeBase", f"mixamorig:{side}Toe_End", [0.0, 0.0, 5.0])
    bvh.add_leaf("mixamorig:Head", "mixamorig:HeadTop_End", [0.0, 18.0, 0.0])
    bvh.set_order("ZXY")
    return Case(bvh, joints, "mixamo", "cm", "y")


def _mixamo_single_spine(tmp_path: Path) -> Case:
    """One spine joint (at the chest) and a neck, metres, 60 fps."""
    bvh, joints = _source(tmp_path, rigid=("spine1", "spine2"), fps=60.0)
    bvh.remove("spine1")
    bvh.remove("spine2")
    bvh.rename(_prefixed(MIXAMO | {"spine3": "Spine"}, "mixamorig:"))
    bvh.scale(0.01)
    return Case(bvh, joints, "topology", "m", "y", ("spine1", "spine2"))


def _hips_spine_head(tmp_path: Path) -> Case:
    """Hips/Spine/Head only: no spine1, spine2, neck or collars; 120 fps."""
    bvh, joints = _source(tmp_path, rigid=("spine1", "spine2", "neck", "left_collar",
                                            "right_collar"), fps=120.0)
    for name in ("spine1", "spine2", "neck", "left_collar", "right_collar"):
        bvh.remove(name)
    bvh.rename(MIXAMO | {"spine3": "Spine"})
    return Case(bvh, joints, "topology", "cm", "y",
                ("spine1", "spine2", "neck", "left_collar", "right_collar"))


def _biped(tmp_path: Path) -> Case:
    """3ds Max Biped: names with spaces, a COM root, thighs on the first spine link,
    clavicles on the neck, fingers, twist and nub bones, T-pose, inches, z-up, 30 fps."""
    bvh, joints = _source(tmp_path, rigid=("neck",), fps=30.0)
    bvh.reparent("left_collar", "neck")
    bvh.reparent("right_collar", "neck")
    bvh.rename(BIPED)
    bvh.insert("Bip01 Pelvis", "Bip01", [j.name for j in bvh.children("Bip01")])
    bvh.insert("Bip01 Spine", "Bip01 Pelvis", ["Bip01 L Thigh", "Bip01 R Thigh", "Bip01 Spine1"],
               0.3 * bvh["Bip01 Spine1"].offset)
    for side, word in (("L", 1.0), ("R", -1.0)):
        _arms_out(bvh, f"Bip01 {side} UpperArm", f"Bip01 {side} Forearm", f"Bip01 {side} Hand",
                  word, 90.0)
        _add_fingers(bvh, f"Bip01 {side} Hand",
                     [f"Bip01 {side} Finger{k}{{}}" for k in range(5)], links=2)
        bvh.add_leaf(f"Bip01 {side} UpperArm", f"Bip01 {side} UpArmTwist",
                     0.5 * bvh[f"Bip01 {side} Forearm"].offset)
        bvh.add_leaf(f"Bip01 {side} Forearm", f"Bip01 {side} ForeTwist",
                     0.5 * bvh[f"Bip01 {side} Hand"].offset)
        bvh.add_leaf(f"Bip01 {side} Toe0", f"Bip01 {side} Toe0Nub", [0.0, 0.0, 4.0])
    bvh.add_leaf("Bip01 Head", "Bip01 HeadNub", [0.0, 17.0, 0.0])
    bvh.scale(1.0 / 2.54)
    bvh.to_z_up()
    return Case(bvh, joints, "topology", "inch", "z")


def _motionbuilder(tmp_path: Path) -> Case:
    """MotionBuilder / HumanIK: Character1_ prefix, a Reference root, roll bones (leaves and
    one in the forearm chain), fingers, A-pose, 120 fps."""
    bvh, joints = _source(tmp_path, fps=120.0)
    bvh.rename(_prefixed(MIXAMO, "Character1_"))
    bvh.insert("Character1_Reference", None, ["Character1_Hips"], order="")
    bvh["Character1_Hips"].offset = np.array([0.0, 95.0, 0.0])  # its channels override it
    for _, side, _ in _SIDES:
        c = f"Character1_{side}"
        _arms_out(bvh, f"{c}Arm", f"{c}ForeArm", f"{c}Hand", 1.0 if side == "Left" else -1.0,
                  45.0)
        bvh.split(f"{c}Hand", f"{c}ForeArmRoll")
        bvh.add_leaf(f"{c}Arm", f"{c}ArmRoll", 0.5 * bvh[f"{c}ForeArm"].offset)
        bvh.add_leaf(f"{c}UpLeg", f"{c}UpLegRoll", 0.5 * bvh[f"{c}Leg"].offset)
        bvh.add_leaf(f"{c}Leg", f"{c}LegRoll", 0.5 * bvh[f"{c}Foot"].offset)
        _add_fingers(bvh, f"{c}Hand", [f"{c}Hand{f}{{}}" for f in
                                       ("Thumb", "Index", "Middle", "Ring", "Pinky")])
    return Case(bvh, joints, "mixamo", "cm", "y")


def _anonymous(tmp_path: Path, drop: tuple[str, ...] = ()) -> Case:
    """No names to go by (J00...), right side written first, unnamed fingers, toe tips and
    head end, A-pose, z-up: chains and sides from topology and geometry alone."""
    bvh, joints = _source(tmp_path)
    for smpl in ("left", "right"):
        _arms_out(bvh, f"{smpl}_shoulder", f"{smpl}_elbow", f"{smpl}_wrist",
                  1.0 if smpl == "left" else -1.0, 45.0)
        _add_fingers(bvh, f"{smpl}_wrist", [f"{smpl}_finger{k}_{{}}" for k in range(5)])
        bvh.add_leaf(f"{smpl}_foot", f"{smpl}_toe_tip", [0.0, 0.0, 4.0])
    bvh.add_leaf("head", "head_top", [0.0, 17.0, 0.0])
    for name in drop:
        bvh.delete(name)
    for name in ("right_hip", "right_collar"):
        if name in bvh:
            bvh.move_first(name)
    bvh.rename({j.name: f"J{k:02d}" for k, j in enumerate(bvh.joints)})
    bvh.to_z_up()
    return Case(bvh, joints, "topology", "cm", "z", sides="geometry")


def _smpl_no_neck_no_toes(tmp_path: Path) -> Case:
    """SMPL names without neck, collars and toes (the ankles end in zero End Sites)."""
    bvh, joints = _source(tmp_path, rigid=("neck", "left_collar", "right_collar"))
    for name in ("neck", "left_collar", "right_collar"):
        bvh.remove(name)
    for side in ("left", "right"):
        bvh.truncate(f"{side}_foot", keep_end_site=False)
    return Case(bvh, joints, "topology", "cm", "y",
                ("neck", "left_collar", "right_collar", "left_foot", "right_foot"))


def _cmu_style(tmp_path: Path) -> Case:
    """CMU-like: zero-length LHipJoint/LowerBack/Neck joints, no spine2, toes as End Sites,
    CMU's length unit (1/0.45 inch), 120 fps."""
    bvh, joints = _source(tmp_path, rigid=("spine2",), fps=120.0)
    bvh.remove("spine2")
    for side in ("left", "right"):
        bvh.truncate(f"{side}_foot", keep_end_site=True)
    bvh.rename(MIXAMO | {"spine1": "Spine", "spine3": "Spine1", "neck": "Neck1"})
    bvh.insert("LHipJoint", "Hips", ["LeftUpLeg"])
    bvh.insert("RHipJoint", "Hips", ["RightUpLeg"])
    bvh.insert("LowerBack", "Hips", ["Spine"])
    bvh.insert("Neck", "Spine1", ["Neck1"])
    bvh.scale(0.01 / UNIT_SCALES["cmu"])
    return Case(bvh, joints, "topology", "cmu", "y", ("spine2",))


CASES = {
    "mixamo_fingers": _mixamo_fingers,
    "mixamo_single_spine_m_60fps": _mixamo_single_spine,
    "hips_spine_head_120fps": _hips_spine_head,
    "biped_inch_zup_30fps_tpose": _biped,
    "motionbuilder_roll_apose_120fps": _motionbuilder,
    "anonymous_zup_apose": _anonymous,
    "smpl_no_neck_no_collars_no_toes": _smpl_no_neck_no_toes,
    "cmu_style_end_site_toes_120fps": _cmu_style,
}


def measure(case: Case, path: Path, mapping: str = "auto") -> dict[str, float]:
    """Read a case back and check it; returns the worst errors (cm) of the read joints and of
    the interpolated ones."""
    path.write_text(case.bvh.text())
    motion = read_bvh(path, mapping=mapping)
    joints, original = motion.joints, case.joints
    assert joints.shape == original.shape
    assert (motion.units, motion.up_axis) == (case.units, case.up_axis)
    assert set(motion.interpolated) == set(case.interpolated)
    assert set(motion.joint_map) == set(JOINT_NAMES) - set(case.interpolated)
    read = [J[n] for n in JOINT_NAMES if n not in case.interpolated]
    error = np.linalg.norm(joints - original, axis=-1)
    assert error[:, read].max() < TOLERANCE
    # Left stays left: every left-right vector points the original's way.
    for limb in ("hip", "ankle", "shoulder", "wrist"):
        ours = joints[:, J[f"left_{limb}"]] - joints[:, J[f"right_{limb}"]]
        theirs = original[:, J[f"left_{limb}"]] - original[:, J[f"right_{limb}"]]
        assert (np.einsum("ta,ta->t", ours, theirs) > 0).all(), limb
    # y is up and the heights are the original's: head over the lowest foot joint, pelvis.
    feet = [J[n] for n in ("left_ankle", "right_ankle", "left_foot", "right_foot")
            if n not in case.interpolated]
    height = joints[:, J["head"], 1] - joints[:, feet, 1].min(axis=1)
    true_height = original[:, J["head"], 1] - original[:, feet, 1].min(axis=1)
    assert (height > 1.2).all()
    assert np.abs(height - true_height).max() < TOLERANCE
    assert np.abs(joints[:, J["pelvis"], 1] - original[:, J["pelvis"], 1]).max() < TOLERANCE
    missing = [J[n] for n in case.interpolated]
    return {"read_cm": 100 * float(error[:, read].max()),
            "height_cm": 100 * float(np.abs(height - true_height).max()),
            "interpolated_cm": 100 * float(error[:, missing].max()) if missing else 0.0,
            "convention": motion.convention, "sides": motion.sides}


@pytest.mark.parametrize("name", sorted(CASES))
def test_variant_keeps_sides_up_axis_and_height(tmp_path, name):
    case = CASES[name](tmp_path)
    path = tmp_path / f"{name}.bvh"
    result = measure(case, path)
    assert (result["convention"], result["sides"]) == (case.convention, case.sides)
    # Interpolated joints land near the originals (the neck bends, the line does not).
    assert result["interpolated_cm"] < 10.0


@pytest.mark.parametrize("name", ["mixamo_fingers", "motionbuilder_roll_apose_120fps"])
def test_topology_agrees_with_the_name_table(tmp_path, name):
    case = CASES[name](tmp_path)
    result = measure(case, tmp_path / f"{name}.bvh", mapping="topology")
    assert result["convention"] == "topology" and result["read_cm"] < 0.01


def test_biped_names_with_spaces_are_read_whole(tmp_path):
    case = _biped(tmp_path)
    path = tmp_path / "biped.bvh"
    path.write_text(case.bvh.text())
    motion = read_bvh(path)
    assert "Bip01 L Thigh" in motion.source_joint_names
    assert motion.joint_map["pelvis"] == "Bip01 Pelvis"
    assert motion.joint_map["neck"] == "Bip01 Neck"
    assert motion.joint_map["left_collar"] == "Bip01 L Clavicle"
    assert motion.joint_map["spine1"] == "Bip01 Spine1"


def test_toes_from_end_sites_and_estimated_toes(tmp_path):
    motion = read_bvh(_write(tmp_path, _cmu_style(tmp_path)))
    assert motion.joint_map["left_foot"] == "LeftFoot End Site"
    case = _smpl_no_neck_no_toes(tmp_path)
    motion = read_bvh(_write(tmp_path, case))
    # The estimated toe is the HumanML3D foot (forward and some 20 degrees down) turned with the
    # ankle; the writer's rest foot points straight forward, so the two differ by that pitch.
    toe = motion.joints[:, J["left_foot"]] - motion.joints[:, J["left_ankle"]]
    truth = case.joints[:, J["left_foot"]] - case.joints[:, J["left_ankle"]]
    cosine = np.einsum("ta,ta->t", toe, truth) / np.linalg.norm(toe, axis=1) / np.linalg.norm(
        truth, axis=1)
    assert (cosine > 0.8).all()


def _write(tmp_path: Path, case: Case, name: str = "case.bvh") -> Path:
    path = tmp_path / name
    path.write_text(case.bvh.text())
    return path


@pytest.mark.parametrize("edit, words", [
    (lambda b: b.delete("mixamorig:LeftUpLeg"), "no left leg chain (hip-knee-ankle)"),
    (lambda b: b.delete("mixamorig:LeftFoot"), "no left leg chain (hip-knee-ankle)"),
    (lambda b: b.delete("mixamorig:RightShoulder"), "no right arm chain (shoulder-elbow-wrist)"),
    (lambda b: b.delete("mixamorig:RightForeArm"), "no right arm chain (shoulder-elbow-wrist)"),
    (lambda b: b.delete("mixamorig:Neck"), "no head chain (neck-head) above 'mixamorig:Spine2'"),
    (lambda b: (b.delete("mixamorig:LeftUpLeg"), b.delete("mixamorig:RightShoulder")),
     "no left leg chain (hip-knee-ankle); no right arm chain (shoulder-elbow-wrist)"),
])
def test_refuses_only_a_missing_leg_arm_or_head(tmp_path, edit, words):
    case = _mixamo_fingers(tmp_path)
    edit(case.bvh)
    path = _write(tmp_path, case)
    with pytest.raises(MotionInputError) as info:
        read_bvh(path)
    assert info.value.kind == "unknown_skeleton" and info.value.path == str(path)
    assert words in str(info.value), str(info.value)


@pytest.mark.parametrize("drop, words", [
    ("left_hip", "no two mirrored leg chains (hip-knee-ankle)"),
    ("right_collar", "no two mirrored arm chains (shoulder-elbow-wrist)"),
    ("neck", "no head chain (neck-head)"),
])
def test_refuses_an_unnamed_skeleton_without_a_limb(tmp_path, drop, words):
    with pytest.raises(MotionInputError) as info:
        read_bvh(_write(tmp_path, _anonymous(tmp_path, drop=(drop,))))
    assert words in str(info.value), str(info.value)


@pytest.mark.parametrize("name, side, part", [
    ("mixamorig:LeftUpLeg", "left", "hip"), ("Character1_RightForeArmRoll", "right", "twist"),
    ("Bip01 L Thigh", "left", "hip"), ("Bip01 R Calf", "right", "knee"),
    ("Bip01 L Clavicle", "left", "collar"), ("Bip01 L UpperArm", "left", "upper_arm"),
    ("Bip01 L Finger01", "left", "finger"), ("Bip01 HeadNub", None, "end"),
    ("Bip01 Pelvis", None, "pelvis"), ("Bip01", None, "other"), ("LHipJoint", "left", "hip"),
    ("LowerBack", None, "spine"), ("Neck1", None, "neck"), ("lShldr", "left", "upper_arm"),
    ("rForeArm", "right", "elbow"), ("upperarm_twist_01_l", "left", "twist"),
    ("forearm.R", "right", "elbow"), ("left_foot", "left", "foot"),
    ("LeftToe_End", "left", "end"), ("mixamorig:HeadTop_End", None, "end"),
    ("RThumb", "right", "finger"), ("LeftHandIndex1", "left", "finger"),
    ("rightshoulder", "right", "shoulder"), ("Chest", None, "spine"), ("J07", None, "other"),
])
def test_parse_joint_name(name, side, part):
    assert parse_joint_name(name) == (side, part)
