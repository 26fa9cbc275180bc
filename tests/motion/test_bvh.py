"""BVH reading (two hand-written naming conventions), writing, round trips and bad input.

Files as people have them (renamed, reduced, extended, rescaled): test_bvh_variants.py.
"""

from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from motion.errors import MotionInputError
from motion.formats.bvh import read_bvh, write_bvh, write_bvh_from_joints
from motion.formats.bvh_skeletons import NAME_TABLES, match_skeleton, normalize_joint_name
from motion.resample import resample_positions
from motion.skeleton import JOINT_INDEX, JOINT_NAMES, bone_lengths, forward_kinematics
from motion.skeleton import target_offsets, target_skeleton_positions

FIXTURES = Path(__file__).parent / "fixtures" / "bvh"
J = JOINT_INDEX


def _spine2_fraction() -> float:
    """Where HumanML3D's spine2 sits between spine1 and spine3, as a fraction of arc length."""
    lengths = bone_lengths(target_skeleton_positions())
    return lengths[J["spine2"]] / (lengths[J["spine2"]] + lengths[J["spine3"]])


def test_cmu_centimetres_z_up_by_hand():
    motion = read_bvh(FIXTURES / "cmu_cm_zup.bvh")
    assert (motion.units, motion.up_axis, motion.convention) == ("cm", "z", "cmu")
    assert motion.source_fps == pytest.approx(40.0) and motion.fps == 20.0
    assert motion.joints.shape == (2, 22, 3)  # 3 frames at 40 fps span 0.05 s: 2 at 20 fps
    first, last = motion.joints
    # Frame 0, rest pose: (x, y, z) cm z-up -> (x, z, -y) / 100 m y-up.
    expected_first = {
        "pelvis": (0, 0.9, 0), "left_hip": (0.1, 0.85, 0), "left_knee": (0.1, 0.45, 0),
        "left_ankle": (0.1, 0.05, 0), "left_foot": (0.1, 0.0, 0.1), "spine1": (0, 1.0, 0),
        "spine3": (0, 1.2, 0), "neck": (0, 1.35, 0), "head": (0, 1.45, 0),
        "left_collar": (0.05, 1.2, 0), "left_shoulder": (0.2, 1.2, 0),
        "left_elbow": (0.45, 1.2, 0), "left_wrist": (0.7, 1.2, 0), "right_wrist": (-0.7, 1.2, 0),
    }
    for name, position in expected_first.items():
        np.testing.assert_allclose(first[J[name]], position, atol=1e-9, err_msg=name)
    # CMU has no spine2: it sits between Spine and Spine1 at HumanML3D's arc-length fraction.
    np.testing.assert_allclose(first[J["spine2"]], (0, 1.0 + 0.2 * _spine2_fraction(), 0),
                               atol=1e-9)
    # Source frame 2: hips at (0, -20, 90) cm turned 90 deg about up; left knee bent 90 deg
    # about its x axis. Left hip offset (10, 0, -5) -> Rz (0, 10, -5); shin (0, 0, -40) ->
    # Rx (0, 40, 0) -> Rz (-40, 0, 0); toe (0, -10, -5) -> Rx (0, 5, -10) -> Rz (-5, 0, -10).
    expected_last = {
        "pelvis": (0, 0.9, 0.2), "left_hip": (0, 0.85, 0.1), "left_knee": (0, 0.45, 0.1),
        "left_ankle": (-0.4, 0.45, 0.1), "left_foot": (-0.45, 0.35, 0.1),
        "left_collar": (0, 1.2, 0.15), "left_shoulder": (0, 1.2, 0.0),
    }
    for name, position in expected_last.items():
        np.testing.assert_allclose(last[J[name]], position, atol=1e-9, err_msg=name)


def test_mixamo_metres_y_up_by_hand():
    motion = read_bvh(FIXTURES / "mixamo_m_yup.bvh")
    assert (motion.units, motion.up_axis, motion.convention) == ("m", "y", "mixamo")
    assert motion.source_joint_names[0] == "mixamorig:Hips"
    assert motion.joints.shape == (3, 22, 3)  # 4 frames at 30 fps -> t = 0, 0.05, 0.1
    first, middle, last = motion.joints
    # Root channels give the absolute position (the root OFFSET 0 1 0 is not added).
    expected_first = {
        "pelvis": (0, 0.95, 0), "spine1": (0, 1.05, 0), "spine2": (0, 1.15, 0),
        "spine3": (0, 1.25, 0), "neck": (0, 1.45, 0), "head": (0, 1.55, 0),
        "left_collar": (0.05, 1.35, 0), "left_shoulder": (0.15, 1.35, 0),
        # LeftArm Zrotation -90 points the forearm down.
        "left_elbow": (0.15, 1.1, 0), "left_wrist": (0.15, 0.85, 0),
        "right_elbow": (-0.4, 1.35, 0), "left_foot": (0.1, 0.05, 0.1),
    }
    for name, position in expected_first.items():
        np.testing.assert_allclose(first[J[name]], position, atol=1e-9, err_msg=name)
    # t = 0.05 s is source frame 1.5: halfway between root z 0.03 and 0.06.
    np.testing.assert_allclose(middle[J["pelvis"]], (0, 0.95, 0.045), atol=1e-6)
    # Source frame 3: hips Yrotation 90 maps (x, y, z) -> (z, y, -x).
    expected_last = {
        "pelvis": (0, 0.95, 0.09), "left_hip": (0, 0.9, -0.01), "left_foot": (0.1, 0.05, -0.01),
        "left_shoulder": (0, 1.35, -0.06), "left_elbow": (0, 1.1, -0.06),
    }
    for name, position in expected_last.items():
        np.testing.assert_allclose(last[J[name]], position, atol=1e-6, err_msg=name)


def test_overrides_and_target_fps():
    motion = read_bvh(FIXTURES / "mixamo_m_yup.bvh", target_fps=30.0, units="cm")
    assert motion.joints.shape == (4, 22, 3) and motion.units == "cm"
    np.testing.assert_allclose(motion.joints[0, 0], (0, 0.0095, 0), atol=1e-12)
    with pytest.raises(ValueError):
        read_bvh(FIXTURES / "mixamo_m_yup.bvh", units="furlong")


def _random_motion(num_frames: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    rotvecs = rng.normal(scale=0.6, size=(num_frames * 22, 3))
    rotations = Rotation.from_rotvec(rotvecs).as_matrix().reshape(num_frames, 22, 3, 3)
    root = rng.normal(scale=0.5, size=(num_frames, 3)) + np.array([0.0, 1.0, 0.0])
    return rotations, root


def test_write_bvh_round_trip_matches_forward_kinematics(tmp_path):
    rotations, root = _random_motion(30, seed=1)
    write_bvh(tmp_path / "a.bvh", rotations, root, fps=20.0)
    motion = read_bvh(tmp_path / "a.bvh")
    assert (motion.units, motion.up_axis, motion.convention) == ("cm", "y", "smpl")
    assert motion.source_joint_names == tuple(sorted(JOINT_NAMES, key=_dfs_rank))
    np.testing.assert_allclose(motion.joints, forward_kinematics(rotations, root), atol=1e-5)


def _dfs_rank(name: str) -> int:
    order = ["pelvis", "left_hip", "left_knee", "left_ankle", "left_foot", "right_hip",
             "right_knee", "right_ankle", "right_foot", "spine1", "spine2", "spine3", "neck",
             "head", "left_collar", "left_shoulder", "left_elbow", "left_wrist", "right_collar",
             "right_shoulder", "right_elbow", "right_wrist"]
    return order.index(name)


def test_write_bvh_from_joints_round_trip(tmp_path):
    rotations, root = _random_motion(40, seed=2)
    joints = forward_kinematics(rotations, root)
    write_bvh_from_joints(tmp_path / "b.bvh", joints, fps=20.0)
    assert np.abs(read_bvh(tmp_path / "b.bvh").joints - joints).max() < 1e-3
    # A skeleton whose pelvis and chest layouts differ from the target's rest directions
    # (like a HumanML3D subject's): the fitted offsets still reproduce it.
    offsets = target_offsets() + np.random.default_rng(3).normal(scale=0.02, size=(22, 3))
    other = forward_kinematics(rotations, root, offsets)
    write_bvh_from_joints(tmp_path / "c.bvh", other, fps=20.0)
    assert np.abs(read_bvh(tmp_path / "c.bvh").joints - other).max() < 1e-3
    # Forcing the target offsets onto that skeleton cannot fit the pelvis triangle.
    write_bvh_from_joints(tmp_path / "d.bvh", other, fps=20.0, offsets=target_offsets())
    assert np.abs(read_bvh(tmp_path / "d.bvh").joints - other).max() > 1e-2


def test_writer_rejects_bad_arrays(tmp_path):
    rotations, root = _random_motion(3, seed=4)
    with pytest.raises(ValueError):
        write_bvh(tmp_path / "x.bvh", rotations[:, :21], root, fps=20.0)
    root[1, 1] = np.nan
    with pytest.raises(ValueError):
        write_bvh(tmp_path / "x.bvh", rotations, root, fps=20.0)
    with pytest.raises(ValueError):
        write_bvh_from_joints(tmp_path / "x.bvh", np.zeros((3, 21, 3)), fps=20.0)


def _corrupt(tmp_path: Path, old: str, new: str, count: int = 1) -> Path:
    text = (FIXTURES / "mixamo_m_yup.bvh").read_text()
    assert old in text
    path = tmp_path / "bad.bvh"
    path.write_text(text.replace(old, new, count))
    return path


def _last_line(text: str) -> str:
    return text.rstrip("\n").rsplit("\n", 1)[1]


@pytest.mark.parametrize("old, new, kind, words", [
    ("Frames: 4", "Frames: 5", "truncated", "truncated"),
    ("Frames: 4", "Frames: 3", "bad_motion", "extra data lines"),
    ("0.0 0.95 0.03", "0.0 abc 0.03", "bad_motion", "line 136: non-numeric"),
    ("0.0 0.95 0.06", "0.0 nan 0.06", "non_finite", "line 137: NaN"),
    ("0.0 0.95 0.06", "0.0 inf 0.06", "non_finite", "NaN or infinite"),
    ("0.0 0.95 0.03 0.0", "0.0 0.95 0.03", "bad_motion", "line 136: 68 values, expected 69"),
    ("MOTION", "NOTION", "bad_motion", "no MOTION section"),
    ("Frame Time: 0.0333333333", "Frame Time: 0", "bad_motion", "Frame Time must be positive"),
    ("CHANNELS 3 Zrotation Xrotation Yrotation", "CHANNELS 3 Zrotation Xrotation Wrotation",
     "bad_hierarchy", "unknown channel 'Wrotation'"),
    ("OFFSET 0.0 0.1 0.0", "OFFSET 0.0 x 0.0", "bad_hierarchy", "expected a number"),
])
def test_bad_input_raises_naming_file(tmp_path, old, new, kind, words):
    path = _corrupt(tmp_path, old, new)
    with pytest.raises(MotionInputError) as info:
        read_bvh(path)
    assert info.value.kind == kind and info.value.path == str(path)
    assert words in str(info.value) and str(info.value).startswith(f"{path}: ")


def test_a_name_no_table_knows_is_mapped_by_topology(tmp_path):
    # No table names LeftThigh: the chains map it, onto the same joints the mixamo table gives.
    motion = read_bvh(_corrupt(tmp_path, "mixamorig:LeftUpLeg", "mixamorig:LeftThigh"))
    assert motion.convention == "topology" and motion.joint_map["left_hip"] == "mixamorig:LeftThigh"
    np.testing.assert_allclose(motion.joints, read_bvh(FIXTURES / "mixamo_m_yup.bvh").joints)
    with pytest.raises(MotionInputError, match=r"left_hip \(LeftUpLeg\)") as info:
        read_bvh(_corrupt(tmp_path, "mixamorig:LeftUpLeg", "mixamorig:LeftThigh"), mapping="names")
    assert info.value.kind == "unknown_skeleton"


def test_too_few_frames_and_broken_braces(tmp_path):
    text = (FIXTURES / "mixamo_m_yup.bvh").read_text()
    head, motion = text.split("MOTION\n")
    rows = motion.splitlines()[2:]
    one_frame = tmp_path / "one.bvh"
    one_frame.write_text(f"{head}MOTION\nFrames: 1\nFrame Time: 0.05\n{rows[0]}\n")
    with pytest.raises(MotionInputError, match="1 frames; need at least 2"):
        read_bvh(one_frame)
    unbalanced = tmp_path / "braces.bvh"
    unbalanced.write_text(head.rstrip().rstrip("}") + "\nMOTION\n" + motion)
    with pytest.raises(MotionInputError, match="HIERARCHY: ended early"):
        read_bvh(unbalanced)


@pytest.mark.parametrize("names, convention", [
    (["Hips", "LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeBase", "RightUpLeg", "RightLeg",
      "RightFoot", "RightToeBase", "Spine", "Spine1", "Neck", "Head", "LeftArm", "LeftForeArm",
      "LeftHand", "RightArm", "RightForeArm", "RightHand", "LeftShoulder", "RightShoulder"], "sfu"),
    (["Hips", "LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToe", "RightUpLeg", "RightLeg",
      "RightFoot", "RightToe", "Spine", "Spine1", "Spine2", "Spine3", "Neck", "Head",
      "LeftShoulder", "LeftArm", "LeftForeArm", "LeftHand", "RightShoulder", "RightArm",
      "RightForeArm", "RightHand"], "four_spine"),
    ([n.upper() for n in JOINT_NAMES] + ["jaw", "left_index1"], "smpl"),
    (["m_avg_Pelvis", "m_avg_L_Hip", "m_avg_R_Hip", "m_avg_Spine1", "m_avg_L_Knee",
      "m_avg_R_Knee", "m_avg_Spine2", "m_avg_L_Ankle", "m_avg_R_Ankle", "m_avg_Spine3",
      "m_avg_L_Foot", "m_avg_R_Foot", "m_avg_Neck", "m_avg_L_Collar", "m_avg_R_Collar",
      "m_avg_Head", "m_avg_L_Shoulder", "m_avg_R_Shoulder", "m_avg_L_Elbow", "m_avg_R_Elbow",
      "m_avg_L_Wrist", "m_avg_R_Wrist"], "smpl"),
])
def test_name_tables_match_conventions(names, convention):
    match = match_skeleton(names, "x.bvh")
    assert match.convention == convention
    named = [JOINT_NAMES[j] for j in np.flatnonzero(match.source_index >= 0)]
    table = NAME_TABLES[convention]
    assert named == [n for n in JOINT_NAMES if table[n] is not None]


def test_unknown_skeleton_lists_missing_joints():
    with pytest.raises(MotionInputError) as info:
        match_skeleton(["root", "thigh", "shin"], Path("robot.bvh"))
    assert info.value.path == "robot.bvh" and "pelvis" in info.value.reason
    assert normalize_joint_name("mixamorig1:Left_Up-Leg ") == "leftupleg"


def test_resample_positions():
    track = np.arange(7, dtype=float)[:, None] * np.array([1.0, 2.0])  # 7 frames at 30 fps
    out = resample_positions(track, 30.0, 20.0)
    np.testing.assert_allclose(out[:, 0], [0.0, 1.5, 3.0, 4.5, 6.0])
    np.testing.assert_allclose(out[:, 1], 2 * out[:, 0])
    np.testing.assert_array_equal(resample_positions(track, 20.0, 20.0), track)
    np.testing.assert_allclose(resample_positions(track, 120.0, 20.0)[:, 0], [0.0, 6.0])
    with pytest.raises(ValueError):
        resample_positions(track, 0.0, 20.0)
