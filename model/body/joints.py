"""Joints of 268-d interaction vectors in torch, differentiable (paper §3.4's B^n needs the
joints of every noisy sample at every denoising step).

An interaction vector is `[x, y, z, sin θ, cos θ]` of the pelvis in the canonical frame + the
263 HumanML3D features. HumanML3D's `ric` features hold each joint relative to the pelvis xz
(y absolute) in the heading frame, so the joints are the ric rotated by θ about +y and moved to
the pelvis xz. With the absolute root taken from the first 5 dims instead of integrating the
velocities, this equals `motion.features.features_to_joints` on consistent vectors.
"""

from __future__ import annotations

import torch

from motion.features import FOOT_CONTACT, RIC, ROT6D, ik_reference
from motion.proxy import BodyProxy
from motion.quality import HIP_ABDUCTION_DEG, HIP_FLEXION_DEG
from motion.root import INTERACTION_DIM, ROOT_DIM
from motion.skeleton import (
    FEET_LEFT,
    FEET_RIGHT,
    FOOT_JOINTS,
    LEFT_HIP,
    LEFT_KNEE,
    NUM_JOINTS,
    PARENTS,
    RAW_OFFSETS,
    RIGHT_HIP,
    RIGHT_KNEE,
    bone_lengths,
    target_skeleton_positions,
)


def interaction_to_joints(vector: torch.Tensor) -> torch.Tensor:
    """(..., N, 268) interaction vectors -> (..., N, 22, 3) joints in the canonical frame.

    The heading is read from the (sin, cos) pair as given: a noisy pair off the unit circle
    scales the horizontal offsets, as the network's input does (no normalisation, so the map
    stays smooth at every step).
    """
    if vector.shape[-1] != INTERACTION_DIM:
        raise ValueError(f"interaction vectors need {INTERACTION_DIM} dims, got {tuple(vector.shape)}")
    pelvis = vector[..., :3]
    sin, cos = vector[..., 3:4], vector[..., 4:5]
    ric = vector[..., ROOT_DIM + RIC.start: ROOT_DIM + RIC.stop].reshape(*vector.shape[:-1], NUM_JOINTS - 1, 3)
    x, y, z = ric[..., 0], ric[..., 1], ric[..., 2]
    joints = torch.stack([cos * x + sin * z + pelvis[..., 0:1], y, cos * z - sin * x + pelvis[..., 2:3]], dim=-1)
    return torch.cat([pelvis[..., None, :], joints], dim=-2)


def _cont6d_to_matrix(cont6d: torch.Tensor) -> torch.Tensor:
    """HumanML3D's 6-D rotations (..., 6) as matrices (..., 3, 3) by Gram-Schmidt."""
    x = torch.nn.functional.normalize(cont6d[..., 0:3], dim=-1, eps=1e-9)
    z = torch.nn.functional.normalize(torch.cross(x, cont6d[..., 3:6], dim=-1), dim=-1, eps=1e-9)
    return torch.stack([x, torch.cross(z, x, dim=-1), z], dim=-1)


def rotations_to_joints(vector: torch.Tensor, lengths: torch.Tensor | None = None) -> torch.Tensor:
    """(..., N, 268) interaction vectors -> (..., N, 22, 3) joints by forward kinematics of the
    skeleton (`lengths` (..., 22) per body, default the target skeleton's) from the features' 6-D
    local rotations, the pelvis and heading of the first 5 dims (as `features_to_joints_by_rotations`
    does with the recovered root): every bone has its length whatever the network predicts."""
    if lengths is None:
        lengths = torch.as_tensor(bone_lengths(target_skeleton_positions()), dtype=vector.dtype, device=vector.device)
    heading = torch.nn.functional.normalize(vector[..., 3:5], dim=-1, eps=1e-9)  # (sin, cos)
    sin, cos, zero, one = heading[..., 0], heading[..., 1], torch.zeros_like(heading[..., 0]), torch.ones_like(heading[..., 0])
    # HumanML3D's root rotation turns the world into the heading frame: by -heading about +y.
    root = torch.stack([torch.stack([cos, zero, -sin], -1), torch.stack([zero, one, zero], -1),
                        torch.stack([sin, zero, cos], -1)], -2)
    local = _cont6d_to_matrix(vector[..., ROOT_DIM + ROT6D.start: ROOT_DIM + ROT6D.stop]
                              .reshape(*vector.shape[:-1], NUM_JOINTS - 1, 6))
    offsets = torch.as_tensor(RAW_OFFSETS, dtype=vector.dtype, device=vector.device)
    reference = ik_reference()
    rotations, joints = [root], [vector[..., :3]]
    for joint in range(1, NUM_JOINTS):
        rotation = rotations[int(reference[joint - 1])] @ local[..., joint - 1, :, :]
        rotations.append(rotation)
        joints.append(joints[int(PARENTS[joint])] + lengths[..., joint, None] * (rotation @ offsets[joint]))
    return torch.stack(joints, dim=-2)


def foot_contact_loss(predicted: torch.Tensor, target: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
    """MDM's foot-contact loss: the mean squared velocity (m/frame) of the predicted foot joints
    (ankles and toes, HumanML3D's contact order) over the frame steps where the target's contact
    labels hold that foot planted.

    Args:
        predicted, target: (B, N, 268) unnormalised interaction vectors; the target's 263-d
            features carry the contact labels (frame i's label is about the step i -> i + 1).
        valid: (B, N) bool, False on padding.
    """
    feet = list(FEET_LEFT + FEET_RIGHT)
    velocity = interaction_to_joints(predicted)[..., feet, :].diff(dim=1)
    contact = target[:, :-1, ROOT_DIM + FOOT_CONTACT.start: ROOT_DIM + FOOT_CONTACT.stop] > 0.5
    weight = (contact & (valid[:, 1:] & valid[:, :-1])[..., None]).to(predicted.dtype)
    return ((velocity ** 2).sum(dim=-1) * weight).sum() / weight.sum().clamp(min=1.0)


def _posed(vector: torch.Tensor) -> torch.Tensor:
    """The joints of (..., N, 268) vectors relative to the pelvis: the pose, without the path."""
    joints = interaction_to_joints(vector)
    return joints - joints[..., :1, :]


def joint_position_loss(predicted: torch.Tensor, target: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
    """MDM's position loss on the pose: the mean squared distance (m^2) between the predicted and
    the target joints relative to their pelvis (of (B, N, 268) unnormalised vectors) over the valid
    frames (the path has the root channels' own MSE)."""
    error = ((_posed(predicted) - _posed(target)) ** 2).sum(-1).mean(-1)
    weight = valid.to(error.dtype)
    return (error * weight).sum() / weight.sum().clamp(min=1.0)


def joint_velocity_loss(predicted: torch.Tensor, target: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
    """MDM's velocity loss on the pose: the mean squared difference (m^2 per frame^2) of the
    predicted and the target pelvis-relative joints' frame-to-frame steps over the valid steps."""
    steps = (_posed(predicted).diff(dim=1) - _posed(target).diff(dim=1)) ** 2
    weight = (valid[:, 1:] & valid[:, :-1]).to(steps.dtype)
    return (steps.sum(-1).mean(-1) * weight).sum() / weight.sum().clamp(min=1.0)


def _bone_lengths(joints: torch.Tensor) -> torch.Tensor:
    """(..., 22) each joint's bone length (0 for the pelvis)."""
    parents = torch.as_tensor(PARENTS[1:])
    bones = (joints[..., 1:, :] - joints[..., parents, :]).norm(dim=-1)
    return torch.cat([torch.zeros_like(bones[..., :1]), bones], dim=-1)


def bone_length_loss(predicted: torch.Tensor, target: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
    """The mean squared difference (m^2) between the predicted bones' lengths and the target
    body's (the dataset's skeleton, or its mirror for mirrored rows) over the valid frames."""
    error = ((_bone_lengths(interaction_to_joints(predicted)) - _bone_lengths(interaction_to_joints(target)))[..., 1:]
             ** 2).mean(-1)
    weight = valid.to(error.dtype)
    return (error * weight).sum() / weight.sum().clamp(min=1.0)


def rotation_position_loss(predicted: torch.Tensor, target: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
    """The position loss through the rotations: the mean squared distance (m^2) between the
    pelvis-relative joints of the predicted 6-D rotations (`rotations_to_joints`, on the target
    body's own bone lengths) and the target's, over the valid frames. It makes the rotations
    describe the body the positions do, so that forward kinematics of them is the body."""
    joints = interaction_to_joints(target)
    posed = rotations_to_joints(predicted, _bone_lengths(joints))
    error = (((posed - posed[..., :1, :]) - (joints - joints[..., :1, :])) ** 2).sum(-1).mean(-1)
    weight = valid.to(error.dtype)
    return (error * weight).sum() / weight.sum().clamp(min=1.0)


# The pose-range loss keeps the thighs this far inside the plausibility check's hip range
# (`motion.quality.implausible_frames`), so that a pose the loss lets pass is not at its edge.
RANGE_MARGIN_DEG = 5.0
_SPINE1 = 3
_SPINE3 = 9
# The most (deg) the pelvis frame's up (to spine1) may turn from the torso's (to spine3) for the
# hip angles in it to describe the thighs: a network's spine1 glitching for a frame (0.27 m, down
# and forward, in a held-out stand-up) turns that frame's pelvis over while the body does not.
PELVIS_UP_AGREEMENT_DEG = 60.0


def _hinge_outside(angle: torch.Tensor, low: float, high: float) -> torch.Tensor:
    """How far (rad) an angle in (-pi, pi] is outside [low, high] (rad) the short way round."""
    above, below = angle - high, low - angle
    around = 2 * torch.pi + low - high  # the outside arc's length
    outside = torch.where(angle > high, torch.minimum(above, around - above),
                          torch.where(angle < low, torch.minimum(below, around - below), torch.zeros_like(angle)))
    return outside.clamp(min=0.0)


def _pelvis_frame(joints: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """(right, up, forward) unit axes (..., 3) of the pelvis of (..., 22, 3) joints, as
    `motion.quality.implausible_frames` has them: hip to hip, towards spine1, up x right."""
    right = torch.nn.functional.normalize(joints[..., RIGHT_HIP, :] - joints[..., LEFT_HIP, :], dim=-1, eps=1e-9)
    spine = joints[..., _SPINE1, :] - joints[..., 0, :]
    up = torch.nn.functional.normalize(spine - (spine * right).sum(-1, keepdim=True) * right, dim=-1, eps=1e-9)
    forward = torch.cross(up, right, dim=-1)
    return right, up, forward


def pelvis_frame_agrees(joints: torch.Tensor, max_deg: float = PELVIS_UP_AGREEMENT_DEG) -> torch.Tensor:
    """(...,) bool: whether the pelvis frame's up (`_pelvis_frame`) of (..., 22, 3) joints lies
    within `max_deg` of the direction from the pelvis to spine3, i.e. whether it is the torso's."""
    _, up, _ = _pelvis_frame(joints)
    torso = torch.nn.functional.normalize(joints[..., _SPINE3, :] - joints[..., 0, :], dim=-1, eps=1e-9)
    return (up * torso).sum(-1) >= torch.cos(torch.deg2rad(torch.tensor(max_deg, dtype=joints.dtype)))


def hip_angles(joints: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """(..., 2) flexion and abduction (rad) of the left and right thigh of (..., 22, 3) joints, in
    the pelvis frame of `motion.quality.implausible_frames` (right: hip to hip; up: to spine1)."""
    right, up, forward = _pelvis_frame(joints)
    flexion, abduction = [], []
    for hip, knee, outward in ((LEFT_HIP, LEFT_KNEE, -right), (RIGHT_HIP, RIGHT_KNEE, right)):
        thigh = joints[..., knee, :] - joints[..., hip, :]
        out = (thigh * outward).sum(-1)
        flexion.append(torch.atan2((thigh * forward).sum(-1), -(thigh * up).sum(-1)))
        # atan2 of the outward part against the rest: asin's gradient is infinite at the poles.
        abduction.append(torch.atan2(out, (thigh - out[..., None] * outward).norm(dim=-1).clamp(min=1e-9)))
    return torch.stack(flexion, -1), torch.stack(abduction, -1)


def thigh_directions(joints: torch.Tensor, flexion: torch.Tensor, abduction: torch.Tensor) -> torch.Tensor:
    """(..., 2, 3) unit directions of the left and right thigh at the given (..., 2) flexion and
    abduction (rad) in the pelvis frame of (..., 22, 3) joints: the inverse of `hip_angles`."""
    right, up, forward = _pelvis_frame(joints)
    outward = torch.stack([-right, right], dim=-2)
    sagittal = torch.sin(flexion)[..., None] * forward[..., None, :] - torch.cos(flexion)[..., None] * up[..., None, :]
    return torch.cos(abduction)[..., None] * sagittal + torch.sin(abduction)[..., None] * outward


def clamp_to_range(angle: torch.Tensor, low: float, high: float) -> torch.Tensor:
    """Angles (rad, in (-pi, pi]) outside [low, high] moved to the nearer end, the short way round."""
    outside = _hinge_outside(angle, low, high) > 0
    to_high = torch.remainder(angle - high, 2 * torch.pi) < torch.remainder(low - angle, 2 * torch.pi)
    return torch.where(outside, torch.where(to_high, torch.full_like(angle, high), torch.full_like(angle, low)), angle)


def pose_range_loss(predicted: torch.Tensor, target: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
    """The plausibility prior: the mean squared amount per valid frame by which the predicted
    body (of (B, N, 268) unnormalised vectors) leaves the human range, summed over its checks:
    each thigh's flexion and abduction outside `motion.quality`'s hip range narrowed by
    `RANGE_MARGIN_DEG` (rad), and each foot joint below the floor (m). The dataset's bodies are
    inside it (`target` is unused: the range is not the ground truth's pose)."""
    joints = interaction_to_joints(predicted)
    margin = torch.pi / 180.0 * RANGE_MARGIN_DEG
    flexion, abduction = hip_angles(joints)
    limits = [(torch.pi / 180.0 * low + margin, torch.pi / 180.0 * high - margin)
              for low, high in (HIP_FLEXION_DEG, HIP_ABDUCTION_DEG)]
    error = ((_hinge_outside(flexion, *limits[0]) ** 2).sum(-1) + (_hinge_outside(abduction, *limits[1]) ** 2).sum(-1)
             + (torch.relu(-joints[..., list(FOOT_JOINTS), 1]) ** 2).sum(-1))
    weight = valid.to(error.dtype)
    return (error * weight).sum() / weight.sum().clamp(min=1.0)


# What a training sample is conditioned on (paper §3.3-3.4): one base serves the interaction
# (start pose + goal pelvis), lifting (a dense root trajectory), a start pose alone, or text only.
MASK_KINDS = ("interaction", "lifting", "start", "none")
# The dense root of lifting: the 5 absolute root values and the 263-d root channels derived from
# them (rotation velocity, xz linear velocity, pelvis height), so that the two agree.
LIFTING_DIMS = ROOT_DIM + 4


def known_masks(kinds: torch.Tensor, lengths: torch.Tensor, num_frames: int) -> torch.Tensor:
    """(B, N, 268) masks of the known values for each sample's kind (indices into `MASK_KINDS`):
    interaction: every value of frame 0 and the pelvis root of the last valid frame; lifting: the
    root channels of every valid frame; start: every value of frame 0; none: nothing."""
    batch = len(kinds)
    mask = torch.zeros(batch, num_frames, INTERACTION_DIM, device=kinds.device)
    rows = torch.arange(batch, device=kinds.device)
    valid = torch.arange(num_frames, device=kinds.device)[None] < lengths.to(kinds.device)[:, None]
    first = (kinds == MASK_KINDS.index("interaction")) | (kinds == MASK_KINDS.index("start"))
    mask[first, 0] = 1.0
    goal = rows[kinds == MASK_KINDS.index("interaction")]
    mask[goal, lengths.to(kinds.device)[goal] - 1, :ROOT_DIM] = 1.0
    lifting = kinds == MASK_KINDS.index("lifting")
    mask[..., :LIFTING_DIMS] += (lifting[:, None] & valid)[..., None].float()
    return mask.clamp(max=1.0)


def draw_kinds(batch: int, weights: tuple[float, ...], generator: torch.Generator | None = None,
               device: torch.device | str = "cpu") -> torch.Tensor:
    """(B,) mask kinds drawn with `weights` (one per `MASK_KINDS`)."""
    if len(weights) != len(MASK_KINDS) or min(weights) < 0 or sum(weights) <= 0:
        raise ValueError(f"mask weights must be {len(MASK_KINDS)} non-negative numbers ({MASK_KINDS}), got {weights}")
    probabilities = torch.tensor(weights, dtype=torch.float64, device=device)
    return torch.multinomial(probabilities, batch, replacement=True, generator=generator)


def body_condition(batch: dict, text: torch.Tensor, kinds: torch.Tensor) -> dict:
    """Condition dict of a collated body batch (`model.body.data.body_collate`): the known
    values are the batch's own motions under the masks of `kinds`."""
    motion = batch["motion"]
    mask = known_masks(kinds, batch["length"], motion.shape[1]).to(motion.dtype)
    return {"text": text, "known": motion * mask, "known_mask": mask, "valid": batch["valid"]}


def proxy_points(joints: torch.Tensor, proxy: BodyProxy | None = None) -> torch.Tensor:
    """(..., P, 3) body-surface points of `motion.proxy.BodyProxy` (default: the average adult)
    posed on joints (..., 22, 3), in torch and differentiable: `BodyProxy.pose` for tensors
    (bone frames, then the proxy's linear map from them to the points)."""
    proxy = proxy or BodyProxy.default()
    bones = torch.as_tensor(proxy.bones, device=joints.device)
    start, end = joints[..., bones[:, 0], :], joints[..., bones[:, 1], :]
    bone = end - start
    axis = bone / bone.norm(dim=-1, keepdim=True).clamp(min=1e-9)
    ref = joints[..., bones[:, 2], :] - joints[..., bones[:, 3], :]
    ref = ref - (ref * axis).sum(-1, keepdim=True) * axis
    up = torch.tensor([0.0, 1.0, 0.0], dtype=joints.dtype, device=joints.device)
    weak = ref.norm(dim=-1, keepdim=True) < 1e-3
    ref = torch.where(weak, up - axis[..., 1:2] * axis, ref)
    e2 = ref / ref.norm(dim=-1, keepdim=True).clamp(min=1e-9)
    frames = torch.stack([start, bone, e2, torch.cross(axis, e2, dim=-1)], dim=-2).flatten(-3, -2)
    weights = torch.as_tensor(proxy.weights, dtype=joints.dtype, device=joints.device)
    return torch.einsum("pk,...kc->...pc", weights, frames)
