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

from motion.features import FOOT_CONTACT, RIC
from motion.proxy import BodyProxy
from motion.root import INTERACTION_DIM, ROOT_DIM
from motion.skeleton import FEET_LEFT, FEET_RIGHT, NUM_JOINTS, PARENTS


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


def joint_position_loss(predicted: torch.Tensor, target: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
    """MDM's position loss: the mean squared distance (m^2) between the predicted and the target
    joints (of (B, N, 268) unnormalised vectors) over the valid frames."""
    error = ((interaction_to_joints(predicted) - interaction_to_joints(target)) ** 2).sum(-1).mean(-1)
    weight = valid.to(error.dtype)
    return (error * weight).sum() / weight.sum().clamp(min=1.0)


def joint_velocity_loss(predicted: torch.Tensor, target: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
    """MDM's velocity loss on the joints: the mean squared difference (m^2 per frame^2) of the
    predicted and the target joints' frame-to-frame steps over the valid steps."""
    steps = (interaction_to_joints(predicted).diff(dim=1) - interaction_to_joints(target).diff(dim=1)) ** 2
    weight = (valid[:, 1:] & valid[:, :-1]).to(steps.dtype)
    return (steps.sum(-1).mean(-1) * weight).sum() / weight.sum().clamp(min=1.0)


def bone_length_loss(predicted: torch.Tensor, target: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
    """The mean squared difference (m^2) between the predicted bones' lengths and the target
    body's (the dataset's skeleton, or its mirror for mirrored rows) over the valid frames."""
    parents = torch.as_tensor(PARENTS[1:])

    def lengths(vector: torch.Tensor) -> torch.Tensor:
        joints = interaction_to_joints(vector)
        return (joints[..., 1:, :] - joints[..., parents, :]).norm(dim=-1)

    error = ((lengths(predicted) - lengths(target)) ** 2).mean(-1)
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
