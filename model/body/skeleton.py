"""The generated body on the dataset's skeleton, its feet planted on the floor by its legs.

The network's joints (`interaction_to_joints`: the features' root-relative positions) have bone
lengths that change from frame to frame; every dataset row has the uniform skeleton's (HumanML3D's
target). `settle_body` turns them into a body:

1. every bone keeps the direction the network gave it and takes its skeleton length, the pelvis
   staying where the sampler put it (`motion.skeleton.on_skeleton`); a bone that turns away for
   a frame or two and back takes the direction of the frames around it (`without_bone_spikes`);
2. a foot near the floor is held still (`foot_planting.hold_planted`, the exact solve), eased in
   and out of its hold over the frames around it (`ease_hold_edges`), unless the network moves it
   as fast as a swing (`foot_planting.swing_weights`): then it is not held but raised, its toe at
   least `SWING_CLEARANCE_M` up (`with_swing_clearance`); the feet of the frames
   after an imposed pose (the interaction's start, a walk after standing up) start from that
   pose's feet and reach the network's over `EASE_FRAMES` frames (`ease_from_pins`); no foot
   target moves more than `FOOT_STEP_MAX_M` a frame (`within_foot_speed`); no foot joint goes
   below the floor; the leg reaches its foot by two-bone IK with the thigh and shin at their
   skeleton lengths, and a foot the leg cannot reach is released (the ankle stops on the line
   to it), never reached by stretching; the toe moves with its ankle;
3. a thigh outside the human hip range (`motion.quality`'s, the plausibility check's) turns with
   its shin and foot about the hip to the range's nearest edge: a joint limit of the solve, as
   an animation rig has (not where the pelvis frame is not the torso's); a foot the turn took
   under the floor (a straight leg turned down under a low pelvis) is lifted back onto it by the
   knee (the same IK), and the limit applied again.
   Holding the feet alone made the legs reach out of that range (lifted "walks backward /
   sideways": thighs out of range on 8-11% of the frames against the network's own 0-1%); the
   network's own rate stays measured on the `joints_network` column.
   Limiting how far a held foot may be from the network's instead (5 cm) cost the interactions'
   foot skating (0.005 -> 0.11) for little (the lifted FID 0.298 -> 0.281).

Every bone then has its skeleton length in every frame. The interaction vectors are recomputed
from these joints (`body_vectors`: HumanML3D's features of the body and the heading they turn by),
so positions, velocities and foot contacts of the output agree, as the dataset's do; the 6-D
rotations stay the network's. HumanML3D's IK reads a joint's rotation off the directions of its
bones, which positions leave under-determined (the twist of a limb, the short hip, collar and
shoulder bones): recomputed, they move away from the rotations the data has (the lifted bodies'
FID went from 0.53 to 1.01 under the `make train` evaluator; keeping the network's, 0.72).
"""

from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F
from scipy import ndimage

from model.body.foot_planting import (
    FOOT_PARTNER,
    LEGS,
    SWING_CLEARANCE_M,
    hold_planted,
    planted_weights,
    swing_weights,
    two_bone_ik,
)
from model.body.joints import clamp_to_range, hip_angles, pelvis_frame_agrees, thigh_directions
from model.body.known_blend import blend_weights
from motion.features import ROT6D, facing_heading, recover_root, skeleton_joints_to_features
from motion.quality import HIP_ABDUCTION_DEG, HIP_FLEXION_DEG, SKATE_HEIGHT_M
from motion.root import ROOT_DIM
from motion.skeleton import FOOT_JOINTS, PARENTS, bone_path_matrix, on_skeleton

# Stiffness of the held feet (`hold_planted`): at 1000 a planted foot moves under a millimetre.
PLANT_STIFFNESS = 1000.0
# The weight of an imposed frame's own foot positions (`hold_planted`'s anchors): it stays put.
PINNED = 1e6
# The fastest a foot joint moves (m per frame, 20 fps): the Loco-3D-FRONT walks' fastest foot step
# is 0.32 m (p99.9 0.28); the lifted network's reached 1.09 (p99.9 0.58), its hold 1.43.
FOOT_STEP_MAX_M = 0.3
# A bone's direction is a spike when it is this far (deg) from its median over this many frames:
# the network's spine1 turned 0.27 m down and forward for two frames of a held-out stand-up.
SPIKE_DEG = 45.0
SPIKE_WINDOW = 5
# Frames over which the feet of the frames after an imposed pose come from its feet (`ease_from_pins`).
EASE_FRAMES = 8
# The hip range the solve keeps (rad): the plausibility check's, a hair inside its edges.
_EDGE = np.radians(0.5)
HIP_FLEXION_RAD = (np.radians(HIP_FLEXION_DEG[0]) + _EDGE, np.radians(HIP_FLEXION_DEG[1]) - _EDGE)
HIP_ABDUCTION_RAD = (np.radians(HIP_ABDUCTION_DEG[0]) + _EDGE, np.radians(HIP_ABDUCTION_DEG[1]) - _EDGE)


def plant_legs(joints: torch.Tensor, valid: torch.Tensor, pinned: torch.Tensor | None = None,
               stiffness: float = PLANT_STIFFNESS, height: float = SKATE_HEIGHT_M) -> torch.Tensor:
    """(B, N, 22, 3) joints on a skeleton with the planted feet held and every foot joint on or
    above the floor (y = 0), moved by the legs at their lengths (see the module docstring);
    the feet of `pinned` (B, N) frames (an imposed pose) stay where they are."""
    feet = list(FOOT_JOINTS)
    weights = planted_weights(joints[:, :, feet], valid, height)
    weights = torch.maximum(weights, weights[..., FOOT_PARTNER])  # a foot is held as a whole
    anchors = None if pinned is None else 1.0 + PINNED * pinned.to(joints.dtype)
    targets = joints[:, :, feet].clone()
    free = joints[:, :, feet, 0::2]
    targets[..., 0::2] = ease_hold_edges(free, hold_planted(free, weights, stiffness, anchors), weights)
    steps = (valid[:, 1:] & valid[:, :-1]).to(joints.dtype)[..., None]  # no swing into padding
    targets = with_swing_clearance(targets, swing_weights(joints[:, :, feet]) * steps)
    if pinned is not None:
        targets = torch.where(pinned.bool()[..., None, None], joints[:, :, feet], ease_from_pins(targets, pinned.bool()))
    targets = within_foot_speed(targets, valid, pinned)
    limited = within_hip_range(_legs_to(joints, targets), pinned)
    sunk = (limited[:, :, feet, 1] < 0).any(-1)[..., None, None]  # a turned leg took its foot under the floor
    if bool(sunk.any()):
        limited = within_hip_range(torch.where(sunk, _legs_to(limited, limited[:, :, feet]), limited), pinned)
    return limited


def with_swing_clearance(feet: torch.Tensor, swing: torch.Tensor, clearance: float = SWING_CLEARANCE_M) -> torch.Tensor:
    """(B, N, 4, 3) foot targets (`FOOT_JOINTS` order) with each swinging foot raised as a whole
    until its toe is at least `clearance` times its swing (`swing_weights` (B, N - 1, 4) of the
    frame steps; a frame takes the larger of its two) above the floor: a foot moving as fast as
    a swing does so off the floor, not sliding along it."""
    swing = torch.maximum(swing, swing[..., FOOT_PARTNER])  # a foot swings as a whole
    frames = torch.zeros(feet.shape[:3], dtype=feet.dtype, device=feet.device)
    frames[:, 1:] = swing
    frames[:, :-1] = torch.maximum(frames[:, :-1], swing)
    toes = slice(2, 4)
    lift = (clearance * frames[:, :, toes] - feet[:, :, toes, 1]).clamp(min=0.0)
    raised = feet.clone()
    raised[:, :, :2, 1] += lift
    raised[:, :, toes, 1] += lift
    return raised


def within_foot_speed(feet: torch.Tensor, valid: torch.Tensor, pinned: torch.Tensor | None = None,
                      limit: float = FOOT_STEP_MAX_M) -> torch.Tensor:
    """(B, N, J, 3) foot targets whose steps are at most `limit` (m per frame): the mean of a
    forward and a backward pass that each follow the targets at that speed at most, so that a
    foot the network (or its hold) put elsewhere in one frame gets there over the frames around
    it. A frame within the limit of both neighbours is unchanged, a `pinned` (B, N) frame (an
    imposed pose) stays where it is; padding (`valid` (B, N)) is left as it is and does not move
    the rest."""
    lengths = valid.sum(-1).tolist()
    pins = torch.zeros(feet.shape[:2], dtype=torch.bool) if pinned is None else pinned.bool()

    def follow(track: torch.Tensor, fixed: list[bool]) -> torch.Tensor:
        out = track.clone()
        for n in range(1, len(track)):
            if fixed[n]:
                continue
            step = track[n] - out[n - 1]
            norm = step.norm(dim=-1, keepdim=True)
            out[n] = out[n - 1] + step * torch.clamp(limit / norm.clamp(min=1e-12), max=1.0)
        return out

    limited = feet.clone()
    for batch, length in enumerate(lengths):
        track, fixed = feet[batch, :length], pins[batch, :length].tolist()
        if length < 2 or bool((track.diff(dim=0).norm(dim=-1) <= limit).all()):
            continue
        limited[batch, :length] = 0.5 * (follow(track, fixed) + follow(track.flip(0), fixed[::-1]).flip(0))
    return limited


def ease_hold_edges(free: torch.Tensor, held: torch.Tensor, weights: torch.Tensor,
                    frames: int = EASE_FRAMES) -> torch.Tensor:
    """(B, N, F, C) the `held` foot positions (`hold_planted` of `free`, under its per-step
    `weights` (B, N - 1, F)) on the planted frames, and on the others their free positions moved
    by the hold's correction at the nearest planted frame before and after, each faded by
    `model.body.known_blend`'s w of the distance to it (0 from `frames` on; the two normalised
    as there). A foot the network slid while on the floor is held about the mean of its slide,
    away from where it lands and lifts off; the hold alone put it there in one frame (steps of
    0.3-1.1 m on held-out walks), eased it gets there over the frames of its swing."""
    planted = torch.maximum(F.pad(weights, (0, 0, 1, 0)), F.pad(weights, (0, 0, 0, 1))) > 0.5  # (B, N, F)
    num_frames = free.shape[1]
    correction = held - free
    index = torch.arange(num_frames, device=free.device)[None, :, None].expand_as(planted)
    fade = torch.cat([blend_weights(frames, free.dtype)[frames - 1:], torch.zeros(1, dtype=free.dtype)]).to(free.device)

    def nearest(marks: torch.Tensor, at: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """The fade weight (B, N, F) of, and the correction at, the planted frame `marks` names."""
        found = marks >= 0
        weight = torch.where(found, fade[(at - marks).abs().clamp(max=frames)], torch.zeros((), dtype=free.dtype))
        picked = torch.gather(correction, 1, marks.clamp(min=0)[..., None].expand_as(correction))
        return weight, picked

    before = torch.cummax(torch.where(planted, index, -1), dim=1).values
    after = num_frames - 1 - torch.cummax(torch.where(planted, num_frames - 1 - index, -1).flip(1), dim=1).values.flip(1)
    after = torch.where(after >= num_frames, torch.full_like(after, -1), after)
    w_before, c_before = nearest(before, index)
    w_after, c_after = nearest(after, index)
    total = (w_before + w_after).clamp(min=1.0)[..., None]
    eased = free + (w_before[..., None] * c_before + w_after[..., None] * c_after) / total
    return torch.where(planted[..., None], held, eased)


def ease_from_pins(feet: torch.Tensor, pinned: torch.Tensor, frames: int = EASE_FRAMES) -> torch.Tensor:
    """(B, N, J, 3) foot targets whose frames after each last `pinned` (B, N) frame of a run
    start from that frame's feet: frame p + j moves towards the pinned frame p by the fade
    w(j) = cos^2(pi j / (2 frames)) of the gap (`model.body.known_blend`'s), so that a network
    foot elsewhere than the imposed pose's is reached over `frames` frames, not in one."""
    fade = blend_weights(frames, feet.dtype)[frames:]  # w(1) .. w(frames - 1)
    eased = feet.clone()
    last = pinned & ~torch.nn.functional.pad(pinned[:, 1:], (0, 1))
    for batch, frame in last.nonzero().tolist():
        for offset, weight in enumerate(fade[: feet.shape[1] - frame - 1], start=1):
            if pinned[batch, frame + offset]:
                break
            eased[batch, frame + offset] += weight * (feet[batch, frame] - feet[batch, frame + offset])
    return eased


def _legs_to(joints: torch.Tensor, feet: torch.Tensor) -> torch.Tensor:
    """(B, N, 22, 3) joints whose legs reach (two-bone IK at their lengths) for the (B, N, 4, 3)
    foot joint targets (`FOOT_JOINTS` order) raised onto the floor; each toe moves with its ankle."""
    moved = joints.clone()
    for index, (hip, knee, ankle, toe) in enumerate(LEGS):
        ankle_target, toe_target = feet[:, :, index], feet[:, :, index + 2]
        lift = torch.relu(-torch.minimum(ankle_target[..., 1], toe_target[..., 1]))  # onto the floor
        ankle_target = ankle_target + torch.stack([torch.zeros_like(lift), lift, torch.zeros_like(lift)], -1)
        toes = joints[:, :, toe] - joints[:, :, ankle]
        moved[:, :, knee], moved[:, :, ankle] = two_bone_ik(joints[:, :, hip], joints[:, :, knee],
                                                             joints[:, :, ankle], ankle_target, toes=toes)
        moved[:, :, toe] = joints[:, :, toe] + moved[:, :, ankle] - joints[:, :, ankle]
    return moved


def within_hip_range(joints: torch.Tensor, pinned: torch.Tensor | None = None) -> torch.Tensor:
    """(B, N, 22, 3) joints whose thighs outside the hip range (`HIP_FLEXION_RAD`,
    `HIP_ABDUCTION_RAD`) are turned, each with its shin and foot, about the hip by the least
    rotation to the range's nearest edge; the rest of the body, the `pinned` (B, N) frames (an
    imposed pose) and the frames whose pelvis frame is not the torso's (`pelvis_frame_agrees`:
    a turn there swung a still leg 0.8 m in one frame) are unchanged."""
    flexion, abduction = hip_angles(joints)
    limited = (clamp_to_range(flexion, *HIP_FLEXION_RAD), clamp_to_range(abduction, *HIP_ABDUCTION_RAD))
    outside = (limited[0] != flexion) | (limited[1] != abduction)
    outside &= pelvis_frame_agrees(joints)[..., None]  # a glitched spine1 is no reason to turn a leg
    if pinned is not None:
        outside &= ~pinned.bool()[..., None]
    if not bool(outside.any()):
        return joints
    wanted = thigh_directions(joints, *limited)
    moved = joints.clone()
    for side, (hip, knee, ankle, toe) in enumerate(LEGS):
        thigh = torch.nn.functional.normalize(joints[..., knee, :] - joints[..., hip, :], dim=-1, eps=1e-9)
        turn = _rotation_between(thigh, wanted[..., side, :])
        chain = joints[..., [knee, ankle, toe], :] - joints[..., hip:hip + 1, :]
        turned = joints[..., hip:hip + 1, :] + (turn[..., None, :, :] @ chain[..., None]).squeeze(-1)
        moved[..., [knee, ankle, toe], :] = torch.where(outside[..., side, None, None], turned,
                                                        joints[..., [knee, ankle, toe], :])
    return moved


def _rotation_between(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """(..., 3, 3) the least rotation taking unit vectors a to b (..., 3) (Rodrigues); an
    opposite pair turns about an axis across a."""
    axis = torch.cross(a, b, dim=-1)
    sin, cos = axis.norm(dim=-1), (a * b).sum(-1)
    across = torch.cross(a, torch.where(a[..., :1].abs() < 0.9, torch.tensor([1.0, 0, 0], dtype=a.dtype),
                                        torch.tensor([0, 1.0, 0], dtype=a.dtype)).expand_as(a), dim=-1)
    axis = torch.where(sin[..., None] > 1e-9, axis, across)
    k = torch.nn.functional.normalize(axis, dim=-1, eps=1e-12)
    zero = torch.zeros_like(k[..., 0])
    cross = torch.stack([torch.stack([zero, -k[..., 2], k[..., 1]], -1), torch.stack([k[..., 2], zero, -k[..., 0]], -1),
                         torch.stack([-k[..., 1], k[..., 0], zero], -1)], -2)
    angle = torch.atan2(sin, cos)[..., None, None]
    eye = torch.eye(3, dtype=a.dtype).expand_as(cross)
    return eye + torch.sin(angle) * cross + (1 - torch.cos(angle)) * cross @ cross


def body_vectors(body: np.ndarray) -> np.ndarray:
    """(N, 268) interaction vectors of a body on the skeleton (N >= 2, y up, floor at 0): the
    HumanML3D features of its joints (one frame extrapolated at the end, as features need N + 1
    frames) and, as the dataset's vectors have, the pelvis and the heading those features turn
    by, so that `interaction_to_joints` gives the body back.

    Raises ValueError where the pose gives no features (no horizontal facing at all)."""
    extended = np.concatenate([body, 2 * body[-1:] - body[-2:-1]])
    features = skeleton_joints_to_features(extended)
    heading = facing_heading(body[0]) + recover_root(features)[0]
    return np.concatenate([body[:, 0], np.sin(heading)[:, None], np.cos(heading)[:, None], features],
                          axis=1).astype(np.float32)


def without_bone_spikes(body: np.ndarray, pinned: np.ndarray | None = None, window: int = SPIKE_WINDOW,
                        max_deg: float = SPIKE_DEG) -> np.ndarray:
    """(N, 22, 3) a body on the skeleton whose bones that turn away for a frame or two and back
    take the direction of the frames around them: a bone more than `max_deg` from the
    component-wise median of its directions over `window` frames (normalised) takes that median,
    and its children follow (the joints are rebuilt from the pelvis). A bone turning smoothly,
    however fast, is its own median and stays; so do the `pinned` (N,) frames."""
    bones = body[:, 1:] - body[:, PARENTS[1:]]
    lengths = np.linalg.norm(bones, axis=-1, keepdims=True)
    directions = bones / np.maximum(lengths, 1e-12)
    median = ndimage.median_filter(directions, size=(window, 1, 1), mode="nearest")
    median /= np.maximum(np.linalg.norm(median, axis=-1, keepdims=True), 1e-12)
    spiked = (directions * median).sum(-1) < np.cos(np.radians(max_deg))
    if pinned is not None:
        spiked &= ~np.asarray(pinned, bool)[:, None]
    if not spiked.any():
        return body
    directions[spiked] = median[spiked]
    offsets = np.concatenate([np.zeros_like(body[:, :1]), directions * lengths], axis=1)
    return body[:, :1] + bone_path_matrix() @ offsets


def settle_body(joints: np.ndarray, pinned: np.ndarray | None = None, plant: bool = True,
                rotations: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray | None]:
    """(joints (N, 22, 3), vectors (N, 268)) of one generated motion's network joints (N >= 2,
    canonical frame): on the skeleton, feet planted by the legs when `plant` (the feet of the
    `pinned` (N,) frames kept), and the body's interaction vectors (`body_vectors`, with the
    network's (N, 126) 6-D `rotations` in place of the recomputed ones when given; None where
    the pose gives none)."""
    body = without_bone_spikes(on_skeleton(joints), pinned)
    if plant:
        valid = torch.ones(1, len(body), dtype=torch.bool)
        pins = None if pinned is None else torch.as_tensor(np.asarray(pinned, bool))[None]
        body = plant_legs(torch.from_numpy(body)[None], valid, pins)[0].numpy()
    try:
        vectors = body_vectors(body)
    except ValueError:
        return body.astype(np.float32), None
    if rotations is not None:
        vectors[:, ROOT_DIM + ROT6D.start:ROOT_DIM + ROT6D.stop] = rotations
    return body.astype(np.float32), vectors
