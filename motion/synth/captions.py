"""Captions written from a clip's true parameters, several paraphrases each.

Directions are only ever named with the words HumanML3D's mirroring swaps ("left"/"right",
"clockwise"/"counterclockwise"), so a mirrored caption describes the mirrored motion.
"""

from __future__ import annotations

import numpy as np

from motion.synth.routes import LocomotionSpec

SUBJECTS = ("a person", "someone", "a man", "a woman", "the person")
VERBS: dict[str, tuple[str, ...]] = {
    "slow": ("walks slowly", "strolls", "walks at a leisurely pace", "ambles"),
    "normal": ("walks", "walks at a normal pace", "walks steadily"),
    "fast": ("walks quickly", "walks briskly", "hurries", "walks fast"),
    "jog": ("jogs", "jogs lightly", "runs at an easy pace"),
    "run": ("runs", "runs fast", "runs quickly"),
}
# Turning left is counterclockwise seen from above (y up, positive yaw).
ROTATION_WORD = {"left": "counterclockwise", "right": "clockwise"}


def _turn_phrases(angle: float, d: str) -> tuple[str, ...]:
    if angle < 70:
        return (f"veers to the {d}", f"turns slightly to the {d}", f"bears {d}")
    if angle < 130:
        return (f"turns {d}", f"makes a {d} turn", f"turns to the {d}")
    return (f"turns around to the {d}", f"makes a sharp {d} turn", f"turns back to the {d}")


def _bodies(spec: LocomotionSpec, verb: str) -> tuple[str, ...]:
    d = spec.direction or ""
    kind = spec.kind
    if kind in ("straight", "run"):
        return (f"{verb} forward", f"{verb} straight ahead", f"{verb} in a straight line")
    if kind == "backward":
        return ("walks backwards", "steps backward", "walks backward slowly", "moves backwards")
    if kind == "sidestep":
        return (f"side steps to the {d}", f"shuffles sideways to the {d}",
                f"steps sideways to the {d}")
    if kind == "curve":
        return (f"{verb} forward while curving to the {d}", f"{verb} along a curve to the {d}",
                f"{verb} and gradually veers to the {d}")
    if kind == "turn":
        return tuple(f"{verb} forward then {p}" for p in _turn_phrases(spec.turn_deg, d)) + \
            tuple(f"{verb} ahead and {p}" for p in _turn_phrases(spec.turn_deg, d))
    if kind == "circle":
        rot = ROTATION_WORD[d]
        return (f"{verb} in a circle {rot}", f"{verb} around in a {rot} circle",
                f"{verb} in a circle to the {d}")
    if kind == "zigzag":
        return (f"{verb} in a zigzag", f"{verb} forward in a zigzag pattern, first to the {d}",
                f"{verb} diagonally back and forth, starting to the {d}")
    if kind == "stop_and_go":
        return (f"{verb} forward, stops for a moment, then keeps going",
                f"{verb}, pauses, and then continues", f"{verb} ahead, halts briefly and walks on")
    raise ValueError(f"unknown locomotion kind {kind!r}")


def locomotion_captions(spec: LocomotionSpec, rng: np.random.Generator, count: int = 3) -> list[str]:
    """`count` distinct paraphrases of `spec`."""
    verb_choices = VERBS.get(spec.pace, VERBS["normal"])
    options = []
    for verb in verb_choices:
        lead = "starts walking and " if spec.start_from_rest and spec.style == "walk" else ""
        if spec.start_from_rest and spec.style == "run":
            lead = "starts running and "
        for body in _bodies(spec, verb):
            options.append(lead + body)
    options = sorted(set(options))
    picks = rng.choice(len(options), size=min(count, len(options)), replace=False)
    subjects = rng.choice(SUBJECTS, size=len(picks))
    return [f"{subject} {options[i]}" for subject, i in zip(subjects, picks)]


STYLE_PHRASES: dict[str, tuple[str, ...]] = {
    "hands_on_lap": ("with their hands on their lap", "resting their hands on their thighs"),
    "arms_crossed": ("with arms crossed", "crossing their arms"),
    "leaning_back": ("and leans back", "leaning back in the seat"),
    "legs_crossed": ("with the {side} leg crossed over the other", "crossing the {side} leg over the other"),
}


def _seated(styles: list[str], crossed: str, rng: np.random.Generator) -> str:
    parts = [str(rng.choice(STYLE_PHRASES[s])).format(side=crossed) for s in styles]
    return parts[0] if len(parts) == 1 else f"{parts[0]}, then {parts[1].removeprefix('and ')}"


def take_captions(cycles: list[tuple[list[str], str]], rng: np.random.Generator,
                  count: int = 3) -> list[str]:
    """Paraphrases of a sitting take; `cycles` holds each sit's style names and crossed leg."""
    seat = ("chair", "seat")
    out = []
    for _ in range(count):
        subject = str(rng.choice(SUBJECTS))
        thing = str(rng.choice(seat))
        text = f"{subject} walks to a {thing}, turns around and sits down {_seated(*cycles[0], rng)}"
        for styles, crossed in cycles[1:]:
            text += f", stands up, walks away, comes back and sits down again {_seated(styles, crossed, rng)}"
        out.append(text + ", then stands up and walks away")
    return list(dict.fromkeys(out))
