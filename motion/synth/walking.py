"""The body plan of a walk or run along a root path: footsteps, pelvis bob, sway and rotation,
spine counter-rotation, contralateral arm swing and a head that looks into turns."""

from __future__ import annotations

import numpy as np
from scipy.ndimage import gaussian_filter1d

from motion.synth.body import ArmPlan, BodyPlan, knee_fronts
from motion.synth.footsteps import foot_track, initial_plants, plan_steps, separate_feet
from motion.synth.frames import heading, left_of, wrap_angle
from motion.synth.gait import ANKLE_HEIGHT, GaitStyle, Person, gait_params
from motion.synth.ik import max_reach
from motion.synth.paths import FPS, RootPath
from motion.synth.posing import bone_length

GRAVITY = 9.81
SWAY_GAIN = 0.35  # pelvis shifts this share of the way towards the supporting foot
OBLIQUITY_GAIN = 0.25  # rad of pelvic drop per metre of swing-foot lift
REFERENCE_STRIDE = 0.7  # foot separation (m) at which the arms reach their swing amplitude
LOOK_AHEAD_S = 0.4
ARM_LAG_S = 0.06


def standing_pelvis_height() -> float:
    """Pelvis height of the target skeleton standing with slightly bent knees."""
    return ANKLE_HEIGHT + max_reach(bone_length(4), bone_length(7), 10.0)


def idle_noise(rng: np.random.Generator, num_frames: int, dims: int, scale: float,
               period_s: float = 1.5) -> np.ndarray:
    """Smooth zero-mean noise (num_frames, dims) with standard deviation about `scale`."""
    sigma = period_s * FPS / 4
    raw = rng.standard_normal((num_frames + int(6 * sigma), dims))
    smooth = gaussian_filter1d(raw, sigma, axis=0)[int(3 * sigma): int(3 * sigma) + num_frames]
    return smooth * scale / max(float(smooth.std()), 1e-9)


def _step_phase(times: np.ndarray, lands: list[float]) -> np.ndarray:
    """Continuous step count: k at the k-th heel strike, linear in between."""
    if len(lands) < 2:
        return np.zeros_like(times)
    lands = np.sort(lands)
    return np.interp(times, lands, np.arange(len(lands)), left=0, right=len(lands) - 1)


def plan_walking(path: RootPath, style: GaitStyle, person: Person,
                 rng: np.random.Generator) -> BodyPlan:
    """The body plan of walking (or running, stepping backwards or sideways) along `path`."""
    n, times = path.num_frames, path.times
    speed = path.speed
    g = gait_params(style, speed, person)
    steps = plan_steps(path, style, person)
    first = initial_plants(path, style, person)
    tracks = (foot_track(steps, first[0], 0, path), foot_track(steps, first[1], 1, path))
    feet = separate_feet(tracks, path.facing)
    forward, left = heading(path.facing), left_of(path.facing)

    activity = np.clip(speed / 0.6, 0.0, 1.0)
    phase = _step_phase(times, [s.land for s in steps])
    bob = -g.bob * activity * (1 + np.cos(2 * np.pi * (phase - g.bob_phase)))
    support = np.stack([~f.swinging for f in feet]).astype(float)
    support = np.where(support.sum(0) == 0, 0.5, support)
    support = gaussian_filter1d(support / support.sum(0), 2.0, axis=1)
    centre = support[0, :, None] * feet[0].ankle + support[1, :, None] * feet[1].ankle
    sway = SWAY_GAIN * np.sum((centre - path.position) * left, axis=-1)
    pelvis = path.position + sway[:, None] * left + idle_noise(rng, n, 3, 0.004)
    pelvis[:, 1] = standing_pelvis_height() - g.pelvis_drop + bob

    separation = np.sum((feet[0].ankle - feet[1].ankle) * forward, axis=-1)
    lift = np.stack([f.ankle[:, 1] - ANKLE_HEIGHT for f in feet])
    oscillation = -g.pelvic_yaw * separation
    accel = gaussian_filter1d(np.gradient(speed) * FPS, 2.0)
    accel_lean = 0.5 * np.arctan(accel / GRAVITY)
    bank = -0.7 * np.arctan(speed * path.turn_rate / GRAVITY)
    noise = idle_noise(rng, n, 4, np.radians(1.2))
    pelvis_angles = np.stack([
        path.facing + oscillation,
        0.4 * g.trunk_lean + accel_lean,
        np.clip(-OBLIQUITY_GAIN * (lift[0] - lift[1]), -0.09, 0.09) + 0.5 * bank,
    ], axis=-1)
    spine_angles = np.stack([
        -1.8 * oscillation + noise[:, 0],
        0.6 * g.trunk_lean + accel_lean + noise[:, 1],
        0.5 * bank + 0.5 * noise[:, 2],
    ], axis=-1)
    future = np.interp(times + LOOK_AHEAD_S, times, path.facing)
    look = np.clip(wrap_angle(future - path.facing), -0.6, 0.6)
    head_angles = np.stack([
        look + 0.8 * oscillation + 2 * noise[:, 3],
        -0.6 * (pelvis_angles[:, 1] + spine_angles[:, 1]) + np.radians(6),
    ], axis=-1)

    # The arms follow the legs' rhythm a little late, as measured arm swing does.
    lagged = np.interp(times - ARM_LAG_S, times, separation)
    swing = np.clip(lagged / REFERENCE_STRIDE, -1.6, 1.6)
    flexion = np.stack([-swing, swing], axis=-1) * g.arm_swing[:, None] + np.radians(4)
    flexion = gaussian_filter1d(np.clip(flexion, -0.9, 0.9), 1.0, axis=0)
    abduction = np.full((n, 2), np.radians(9 if style != "run" else 13))
    elbow = g.elbow[:, None] + 0.35 * np.maximum(flexion, 0)
    return BodyPlan(
        pelvis=pelvis, pelvis_angles=pelvis_angles, spine_angles=spine_angles,
        head_angles=head_angles, feet=feet,
        knee_front=knee_fronts(pelvis_angles[:, 0], feet),
        arms=ArmPlan(flexion, abduction, elbow),
    )
