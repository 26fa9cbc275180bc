"""Procedural motion synthesizer: locomotion clips and sitting takes on the target skeleton.

Motions are built as local joint rotations (footstep-planned gait, two-bone IK for planted
feet and reaching hands) and turned into joints by `motion.skeleton.forward_kinematics`.
"""

from motion.synth.clip import SynthClip, SynthTake
from motion.synth.locomotion import synthesize_locomotion
from motion.synth.sitting import synthesize_sitting_take

__all__ = ["SynthClip", "SynthTake", "synthesize_locomotion", "synthesize_sitting_take"]
