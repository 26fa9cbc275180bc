from model.bench import loader_throughput, sampling_time, train_throughput


def test_bench_functions_report_positive_rates(nav_data, tmp_path, make_config):
    cfg = make_config("nav-base")
    loader = loader_throughput(nav_data, cfg, batches=2)
    assert set(loader) == {"loader_crops_per_s", "loader_samples_per_s"}
    training = train_throughput(nav_data, cfg, tmp_path, steps=1)
    assert set(training) == {"train_samples_per_s_nav-base", "train_samples_per_s_nav-scene"}
    sampling = sampling_time(tmp_path / "nav-scene" / "last.pt", nav_data, step_counts=(4, 2))
    assert set(sampling) == {"sample_s_per_trajectory_4_steps", "sample_s_per_trajectory_2_steps"}
    assert all(v > 0 for d in (loader, training, sampling) for v in d.values())
