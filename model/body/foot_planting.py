"""Foot-planting guidance for the full body: a proximal step on the predicted x0 that holds the
feet still while they are near the floor.

A briefly trained body model given only a pelvis path returns feet that glide with the pelvis
(the mean over the gait's phases). The objective "a foot near the floor does not move" is a
quadratic in the foot positions whose gradient step is unstable at the weights that matter (a
stance of ten frames must move a foot by up to 15 cm, while the frame-to-frame mode diverges),
so the step is solved exactly instead: for each foot joint and horizontal axis,

    p* = argmin_p  sum_n |p_n - p^_n|^2 + k * sum_n w_n |p_{n+1} - p_n|^2,

a tridiagonal system, with w_n a sigmoid of how far the foot is below `height` on frames n and
n + 1 (shared by a foot's ankle and toe) and k the stiffness. Each knee then follows its ankle by
two-bone IK (thigh and shin keep their lengths, the knee stays in the leg's plane). The new
joints are written back into the 263-d features' root-relative positions.

It is applied at every step, the last included, so the returned feet are planted: a denoiser
that hardly reads x_t (the `small` body-base) drops what earlier steps planted, and the last
step is then what plants them, as a foot-contact clean-up of the output would. A denoiser that
follows x_t (`DenoiserConfig.xt_skip`) carries each step's planting to the next.
"""

from __future__ import annotations

import numpy as np
import torch

from model.body.joints import interaction_to_joints
from model.core.diffusion import X0Correction
from motion.features import RIC
from motion.quality import SKATE_HEIGHT_M
from motion.root import ROOT_DIM
from motion.skeleton import (
    FOOT_JOINTS,
    LEFT_ANKLE,
    LEFT_FOOT,
    LEFT_HIP,
    LEFT_KNEE,
    RIGHT_ANKLE,
    RIGHT_FOOT,
    RIGHT_HIP,
    RIGHT_KNEE,
)

# How far a straightened leg may stretch to keep a held ankle (`two_bone_ik`): not at all, a
# foot the leg cannot reach is released.
STRETCH = 1.0
# How far off the toes' side of the hip-ankle line a knee may bend (`two_bone_ik`): in the data
# the bend is within 12.5 degrees of it in 99% of the bent-knee frames, 38 at most.
KNEE_PLANE_DEG = 40.0
# The data weight of a frame whose pose is known, against 1 elsewhere: it stays where it is.
KNOWN_ANCHOR = 1e4
# FOOT_JOINTS order (left ankle, right ankle, left toe, right toe): the other joint of each foot.
FOOT_PARTNER = [2, 3, 0, 1]
# A foot's horizontal step (m per frame, 20 fps) from which it is leaving its stance, and from
# which it is in its swing (`swing_weights`). The network's feet stay near the floor while they
# swing forward with the pelvis (lifted walks: the low ankle moves at the pelvis's speed, where the
# data's stands still); holding them there by height alone dragged them along the stance and out
# in front (ankles 0.47 m ahead of the pelvis at the 95th percentile, the data's 0.22).
SWING_SPEED_M = (0.03, 0.06)
# The least height (m) of a swinging foot's toe (`model.body.skeleton`): the data's feet that move
# 10-20 cm a frame are above 5.4 cm in 95% of the frames, their median 12 cm.
SWING_CLEARANCE_M = 0.07
LEGS = ((LEFT_HIP, LEFT_KNEE, LEFT_ANKLE, LEFT_FOOT), (RIGHT_HIP, RIGHT_KNEE, RIGHT_ANKLE, RIGHT_FOOT))


def swing_weights(feet: torch.Tensor) -> torch.Tensor:
    """(B, N - 1, F) in [0, 1]: how much each of the (B, N, F, 3) foot joints is in its swing over
    each frame step: a smoothstep of its horizontal step from `SWING_SPEED_M[0]` (0) to
    `SWING_SPEED_M[1]` (1)."""
    step = (feet[:, 1:, :, 0::2] - feet[:, :-1, :, 0::2]).norm(dim=-1)
    ramp = ((step - SWING_SPEED_M[0]) / (SWING_SPEED_M[1] - SWING_SPEED_M[0])).clamp(0.0, 1.0)
    return ramp * ramp * (3.0 - 2.0 * ramp)


def planted_weights(feet: torch.Tensor, valid: torch.Tensor, height: float = SKATE_HEIGHT_M,
                    softness: float = 0.01) -> torch.Tensor:
    """(B, N - 1, F) in [0, 1]: how planted each of the (B, N, F, 3) foot joints is over each
    frame step: a sigmoid of `height` minus the higher of its two heights,
    times 1 - `swing_weights` (a foot the network moves as fast as a swing is not held, however
    low); 0 off the valid steps."""
    highest = torch.maximum(feet[:, 1:, :, 1], feet[:, :-1, :, 1])
    steps = (valid[:, 1:] & valid[:, :-1]).to(feet.dtype)[..., None]
    return torch.sigmoid((height - highest) / softness) * (1.0 - swing_weights(feet)) * steps


def hold_planted(positions: torch.Tensor, weights: torch.Tensor, stiffness: float,
                 anchors: torch.Tensor | None = None) -> torch.Tensor:
    """(B, N, F, C) positions moved to the minimiser of sum_n a_n |p_n - positions_n|^2 +
    stiffness * sum_n weights_n |p_{n+1} - p_n|^2 (`weights` (B, N - 1, F)), per joint and
    channel; `anchors` a (B, N) weighs each frame's own position (default 1; large: the frame
    stays where it is)."""
    w = stiffness * weights.permute(0, 2, 1)  # (B, F, N - 1)
    anchor = (torch.ones(w.shape[0], w.shape[-1] + 1, dtype=w.dtype, device=w.device) if anchors is None
              else anchors.to(w))[:, None].expand(-1, w.shape[1], -1)  # (B, F, N)
    diagonal = anchor.clone()
    diagonal[..., :-1] += w
    diagonal[..., 1:] += w
    system = torch.diag_embed(diagonal) - torch.diag_embed(w, 1) - torch.diag_embed(w, -1)
    # Cholesky (the system is symmetric positive definite): LU's row swaps failed in MKL
    # (SLASWP, parameter 6) and hung after a change of torch's thread count.
    factor = torch.linalg.cholesky(system)
    target = positions.permute(0, 2, 1, 3) * anchor[..., None]
    return torch.cholesky_solve(target, factor).permute(0, 2, 1, 3)


def two_bone_ik(hip: torch.Tensor, knee: torch.Tensor, ankle: torch.Tensor, target: torch.Tensor,
                stretch: float = STRETCH, toes: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor]:
    """(knee, ankle), each (..., 3): the leg hip-knee-ankle moved so that the ankle is at `target`,
    the thigh and shin keeping their lengths and the knee bent in the plane of hip, target and
    the old knee. A target beyond the leg's reach straightens the leg (stretched by the factor
    `stretch` at most; 1: not at all) and the ankle stops on the line to the target (it lifts off,
    as a heel does at the end of a stance). With `toes` (..., 3), the foot's forward direction,
    the knee bends forwards, as a hinge does: its bend, off the hip-ankle line, is turned towards
    the toes' side of that line until it is at most `KNEE_PLANE_DEG` from it (an old knee behind
    the line, beside it or on it would bend the knee backwards or sideways)."""
    thigh = (knee - hip).norm(dim=-1, keepdim=True)
    shin = (ankle - knee).norm(dim=-1, keepdim=True)
    reach = target - hip
    distance = reach.norm(dim=-1, keepdim=True).clamp(min=1e-6)
    axis = reach / distance
    distance = torch.minimum(distance, stretch * (thigh + shin))
    scale = (distance / (thigh + shin)).clamp(min=1.0)
    thigh, shin = thigh * scale, shin * scale
    along = (thigh ** 2 - shin ** 2 + distance ** 2) / (2 * distance)
    across = (thigh ** 2 - along ** 2).clamp(min=0.0).sqrt()
    bend = knee - hip
    bend = bend - (bend * axis).sum(-1, keepdim=True) * axis
    if toes is not None:
        forward = toes - (toes * axis).sum(-1, keepdim=True) * axis
        forward = forward / forward.norm(dim=-1, keepdim=True).clamp(min=1e-9)
        ahead = (bend * forward).sum(-1, keepdim=True)
        side = bend - ahead * forward
        width = side.norm(dim=-1, keepdim=True)
        angle = torch.atan2(width, ahead).clamp(max=np.radians(KNEE_PLANE_DEG))
        turned = torch.cos(angle) * forward + torch.sin(angle) * side / width.clamp(min=1e-9)
        flat = bend.norm(dim=-1, keepdim=True) < 0.02 * thigh  # a straight leg: no plane to keep
        bend = torch.where(flat, forward, turned)
    bend = bend / bend.norm(dim=-1, keepdim=True).clamp(min=1e-6)
    return hip + along * axis + across * bend, hip + distance * axis


def _ric_index(joint: int) -> int:
    return ROOT_DIM + RIC.start + (joint - 1) * 3


def plant_feet(vector: torch.Tensor, valid: torch.Tensor, stiffness: float, height: float = SKATE_HEIGHT_M,
               softness: float = 0.01, anchors: torch.Tensor | None = None) -> torch.Tensor:
    """(B, N, 268) interaction vectors (metres) with the feet held while planted (see the module),
    the legs following by IK (`two_bone_ik`) and the toes keeping their distance from the ankles; only the root-relative positions
    of ankles, toes and knees change. `anchors` (B, N): how strongly each frame's feet stay where
    they are (`hold_planted`; default 1)."""
    joints = interaction_to_joints(vector)
    feet = list(FOOT_JOINTS)
    weights = planted_weights(joints[:, :, feet], valid, height, softness)
    # A foot is held as a whole while either of its joints is planted, so it keeps its length.
    weights = torch.maximum(weights, weights[..., FOOT_PARTNER])
    moved = joints.clone()
    moved[:, :, feet, 0::2] = hold_planted(joints[:, :, feet, 0::2], weights, stiffness, anchors)
    for hip, knee, ankle, toe in LEGS:
        held = moved[:, :, ankle]
        moved[:, :, knee], moved[:, :, ankle] = two_bone_ik(joints[:, :, hip], joints[:, :, knee], joints[:, :, ankle], held)
        moved[:, :, toe] += moved[:, :, ankle] - held  # where the leg falls short, the toe goes along
    sin, cos = vector[..., 3:4], vector[..., 4:5]
    scale = sin ** 2 + cos ** 2
    out = vector.clone()
    for joint in (*feet, LEFT_KNEE, RIGHT_KNEE):
        dx = moved[:, :, joint, 0] - vector[..., 0]
        dz = moved[:, :, joint, 2] - vector[..., 2]
        index = _ric_index(joint)
        # Inverse of `interaction_to_joints`'s heading rotation.
        out[..., index] = (cos[..., 0] * dx - sin[..., 0] * dz) / scale[..., 0]
        out[..., index + 1] = moved[:, :, joint, 1]
        out[..., index + 2] = (sin[..., 0] * dx + cos[..., 0] * dz) / scale[..., 0]
    return out


def foot_planting_correction(stiffness: float, known: torch.Tensor, known_mask: torch.Tensor, valid: torch.Tensor,
                             mean: torch.Tensor, std: torch.Tensor) -> X0Correction:
    """The sampler's x0 correction (on normalised x0) that plants the feet of x0 with the known
    values imposed (so the pelvis is the one the sample will have), at every step. A frame whose
    whole pose is known (e.g. the pose a walk continues from) anchors the feet: the planted feet
    of the frames after it start where its feet are, instead of pulling it to theirs, which
    the imposition then undid (measured: a foot 0.86 m from one frame to the next)."""
    anchors = torch.where(known_mask[..., ROOT_DIM:].bool().all(-1), KNOWN_ANCHOR, 1.0)

    def correction(x0: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
        imposed = torch.where(known_mask.bool(), known, x0)
        planted = plant_feet(imposed * std + mean, valid, stiffness, anchors=anchors)
        return (planted - mean) / std * (1 - known_mask) + x0 * known_mask

    return correction
