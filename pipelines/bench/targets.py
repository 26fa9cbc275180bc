"""What the benchmarks are measured against: paper-scale sizes and the issues' targets."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class BenchTargets:
    """Targets recorded beside the numbers each benchmark compares with them.

    Args:
        loco3dfront_paper_rows: Loco-3D-FRONT rows at paper scale (~9.5k clips x 10 rooms, mirrored).
        loco3dfront_paper_minutes: target wall time of the paper-scale Loco-3D-FRONT build.
        sampaug_paper_takes: SAMP sitting takes at paper scale.
        sampaug_paper_minutes: target wall time of the paper-scale SAMP augmentation build.
        loader_over_training: how many times faster than the faster training stage the model's
            loader must deliver samples.
    """

    loco3dfront_paper_rows: int = 190_000
    loco3dfront_paper_minutes: int = 15
    sampaug_paper_takes: int = 80
    sampaug_paper_minutes: int = 20
    loader_over_training: float = 5.0
