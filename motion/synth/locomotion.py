"""Procedural locomotion clips: `synthesize_locomotion(clip_id, seed)`."""

from __future__ import annotations

from motion.seeding import item_rng
from motion.synth.body import solve_body
from motion.synth.captions import locomotion_captions
from motion.synth.clip import SynthClip
from motion.synth.gait import Person
from motion.synth.paths import FPS
from motion.synth.routes import PRE_ROLL_FRAMES, build_path, sample_spec
from motion.synth.walking import plan_walking


def synthesize_locomotion(clip_id: str, seed: int) -> SynthClip:
    """One locomotion clip (40-196 frames), seeded by `(seed, clip_id)`.

    The first frame's pelvis is at the xz origin, facing +Z.
    """
    rng = item_rng(seed, clip_id)
    spec = sample_spec(rng)
    path = build_path(spec, rng).canonical(PRE_ROLL_FRAMES)
    person = Person.sample(rng)
    local, joints = solve_body(plan_walking(path, spec.style, person, rng))
    clip = slice(PRE_ROLL_FRAMES, PRE_ROLL_FRAMES + spec.num_frames)
    local, joints = local[clip], joints[clip]
    joints[:, :, [0, 2]] -= joints[0, 0, [0, 2]]
    params = spec.to_dict() | {"fps": FPS, "person": vars(person)}
    return SynthClip(
        clip_id=clip_id, joints=joints, local_rotations=local,
        root_positions=joints[:, 0].copy(), captions=locomotion_captions(spec, rng),
        params=params,
    )
