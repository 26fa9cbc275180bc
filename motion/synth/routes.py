"""Locomotion clip kinds: sampling their parameters and building their root paths."""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from motion.synth.frames import minimum_jerk
from motion.synth.gait import GaitStyle
from motion.synth.paths import FPS, RootPath, integrate_path

MIN_FRAMES, MAX_FRAMES = 40, 196
MAX_CIRCLE_RATE = 1.0  # rad/s
# Simulated before and after the clip and cut, so clips may start and end mid-stride.
PRE_ROLL_FRAMES = 40
POST_ROLL_FRAMES = 20

# kind -> (sampling weight, minimum frames)
KINDS: dict[str, tuple[float, int]] = {
    "straight": (0.18, 40), "run": (0.10, 40), "backward": (0.06, 40), "sidestep": (0.07, 40),
    "curve": (0.13, 60), "turn": (0.14, 60), "circle": (0.10, 100), "stop_and_go": (0.10, 100),
    "zigzag": (0.12, 90),
}
# pace -> speed range (m/s)
PACES: dict[str, tuple[float, float]] = {
    "slow": (0.8, 1.05), "normal": (1.05, 1.45), "fast": (1.45, 1.8),
    "jog": (2.0, 2.8), "run": (2.8, 4.0), "backward": (0.5, 1.0), "sidestep": (0.25, 0.45),
}


@dataclass(frozen=True)
class LocomotionSpec:
    """What a locomotion clip does; angles in degrees, lengths in metres."""

    kind: str
    style: GaitStyle
    pace: str
    speed: float
    num_frames: int
    direction: str | None = None  # "left" / "right" (turning, curving, stepping, first zig)
    turn_deg: float | None = None
    radius_m: float | None = None
    pause_s: float | None = None
    start_from_rest: bool = False

    def to_dict(self) -> dict:
        """JSON-serialisable parameters."""
        return {k: v for k, v in asdict(self).items() if v is not None}


def sample_spec(rng: np.random.Generator) -> LocomotionSpec:
    """A random locomotion clip specification."""
    names = list(KINDS)
    weights = np.array([KINDS[k][0] for k in names])
    kind = str(rng.choice(names, p=weights / weights.sum()))
    num_frames = int(rng.integers(KINDS[kind][1], MAX_FRAMES + 1))
    direction = str(rng.choice(["left", "right"]))
    if kind == "backward":
        style, pace = "backward", "backward"
    elif kind == "sidestep":
        style, pace = "sidestep", "sidestep"
    elif kind == "run" or (kind in ("curve", "turn", "zigzag") and rng.random() < 0.2):
        style, pace = "run", str(rng.choice(["jog", "run"]))
    else:
        style, pace = "walk", str(rng.choice(["slow", "normal", "fast"], p=[0.3, 0.45, 0.25]))
    speed = float(rng.uniform(*PACES[pace]))
    spec = dict(kind=kind, style=style, pace=pace, speed=round(speed, 3), num_frames=num_frames)
    duration = num_frames / FPS
    if kind in ("curve", "turn", "zigzag", "sidestep", "circle"):
        spec["direction"] = direction
    if kind == "curve":
        spec["radius_m"] = round(float(rng.uniform(2.5, 7.0) * (1 + (style == "run"))), 2)
    elif kind == "turn":
        spec["turn_deg"] = round(float(rng.uniform(45, 180 if style == "walk" else 100)), 1)
    elif kind == "zigzag":
        spec["turn_deg"] = round(float(rng.uniform(50, 90)), 1)
    elif kind == "circle":
        # About one lap, turning at most ~1 rad/s as people do on tight circles (>= 286 deg
        # in the shortest, 5 s, circle clips).
        laps = rng.uniform(0.8, 1.2)
        radius = np.clip(speed * duration / (2 * np.pi * laps), max(0.8, speed / MAX_CIRCLE_RATE), 3.5)
        spec["radius_m"] = round(float(radius), 2)
    elif kind == "stop_and_go":
        spec["pause_s"] = round(float(rng.uniform(0.6, min(2.0, duration - 3.5))), 2)
    spec["start_from_rest"] = kind not in ("stop_and_go", "circle") and bool(rng.random() < 0.25)
    return LocomotionSpec(**spec)


def _pulse(t: np.ndarray, start: float, duration: float) -> np.ndarray:
    """1 inside [start, start + duration], 0 outside."""
    return ((t >= start) & (t < start + duration)).astype(float)


def build_path(spec: LocomotionSpec, rng: np.random.Generator) -> RootPath:
    """The root path of `spec` with `PRE_ROLL_FRAMES` of lead-in and `POST_ROLL_FRAMES` after."""
    n = spec.num_frames + PRE_ROLL_FRAMES + POST_ROLL_FRAMES
    t = np.arange(n) / FPS
    t0 = PRE_ROLL_FRAMES / FPS
    clip_t = t - t0
    duration = spec.num_frames / FPS
    sign = 1.0 if spec.direction == "left" else -1.0
    speed = np.full(n, spec.speed)
    turn_rate = np.zeros(n)
    facing_offset = 0.0
    if spec.start_from_rest:
        speed *= minimum_jerk((clip_t - 0.3) / 1.6)
    if spec.kind == "backward":
        facing_offset = np.pi
    elif spec.kind == "sidestep":
        facing_offset = -sign * np.pi / 2
    elif spec.kind == "curve":
        start = float(rng.uniform(0.0, 0.3)) * duration
        turn_rate = sign * spec.speed / spec.radius_m * (clip_t >= start)
    elif spec.kind == "circle":
        turn_rate = np.full(n, sign * spec.speed / spec.radius_m)
    elif spec.kind == "turn":
        rate = np.radians(160 if spec.style == "walk" else 120)
        span = np.radians(spec.turn_deg) / rate
        start = float(rng.uniform(0.3, 0.6)) * max(duration - span, 0.5)
        window = _pulse(clip_t, start, span)
        turn_rate = sign * rate * window
        speed *= 1 - 0.35 * (spec.turn_deg / 180) * window
    elif spec.kind == "zigzag":
        leg = float(rng.uniform(1.0, 1.5))
        rate = np.radians(150)
        span = np.radians(spec.turn_deg) / rate
        k = 0
        for start in np.arange(0.4, duration - span, leg):
            # The first zig turns half as far, so the path zig-zags about one heading.
            share = 0.5 if k == 0 else 1.0
            turn_rate += sign * (-1) ** k * rate * share * _pulse(clip_t, start, span)
            k += 1
    elif spec.kind == "stop_and_go":
        stop = float(rng.uniform(1.4, duration - spec.pause_s - 1.6))
        slow = minimum_jerk((clip_t - stop + 1.2) / 1.2)
        go = minimum_jerk((clip_t - stop - spec.pause_s) / 1.4)
        speed *= 1 - slow + go
    return integrate_path(speed, turn_rate, facing_offset)
