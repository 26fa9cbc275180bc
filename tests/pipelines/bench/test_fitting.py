from dataclasses import replace

import numpy as np
import pytest

from pipelines.bench.fitting import bench_fitting, synthetic_seated_points
from sampaug.fitting import FitConfig


def test_bench_reports_both_paths_and_they_agree():
    config = replace(FitConfig(), iterations=5, top_k=2)
    result = bench_fitting(num_chairs=2, num_frames=4, config=config)
    assert result["chairs"] == 2 and result["iterations"] == 5
    assert result["fits_per_s_batched"] > 0 and result["fits_per_s_unbatched"] > 0
    assert result["speedup"] == pytest.approx(result["fits_per_s_batched"] / result["fits_per_s_unbatched"])
    assert result["max_transform_difference"] < 1e-4
    assert result["accepted_batched"] == result["accepted_unbatched"]


def test_synthetic_seated_points_layout():
    seated = synthetic_seated_points(3, seat_height=0.5, yaw=np.pi / 2, position=(1.0, 2.0))
    assert seated.points.shape[0] == 3 and seated.pelvis.shape == (3, 3)
    buttocks = seated.points[:, seated.masks["buttocks"]]
    thighs = seated.points[:, seated.masks["thighs"]]
    assert np.abs(buttocks[..., 1] - 0.5).max() < 0.02
    # Facing +X (yaw 90 degrees): thighs lie ahead of the buttocks along x.
    assert thighs[..., 0].mean() > buttocks[..., 0].mean() + 0.1
    assert sum(m.sum() for m in seated.masks.values()) == seated.points.shape[1]
