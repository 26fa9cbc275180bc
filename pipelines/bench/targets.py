"""What the benchmarks are measured against: paper-scale sizes and the issues' targets."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class BenchTargets:
    """Targets recorded beside the numbers each benchmark compares with them.

    Args:
        loco3dfront_paper_motions, loco3dfront_paper_houses: the paper-scale Loco-3D-FRONT
            sources (~9.5k HumanML3D locomotion clips; `make datasets SCALE=paper`'s houses).
        loco3dfront_paper_minutes: target wall time of the paper-scale Loco-3D-FRONT build.
        sampaug_paper_takes: SAMP sitting takes at paper scale.
        sampaug_paper_minutes: target wall time of the paper-scale SAMP augmentation build.
        loader_over_training: how many times faster than the faster training stage the model's
            loader must deliver samples.
    """

    loco3dfront_paper_motions: int = 9_500
    loco3dfront_paper_houses: int = 1_200
    loco3dfront_paper_minutes: int = 15
    sampaug_paper_takes: int = 80
    sampaug_paper_minutes: int = 20
    loader_over_training: float = 5.0
