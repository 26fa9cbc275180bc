import pipelines.bench.model as bench
from pipelines.bench.model import loader_throughput, sampling_time, train_throughput
from pipelines.bench.targets import BenchTargets


def test_bench_functions_report_positive_rates(nav_data, tmp_path, make_config):
    cfg = make_config("nav-base")
    loader = loader_throughput(nav_data, cfg, batches=2)
    assert set(loader) == {"loader_crops_per_s", "loader_samples_per_s"}
    training = train_throughput(nav_data.parent, [cfg, make_config("nav-scene")], tmp_path, steps=1)
    assert set(training) == {"train_samples_per_s_nav-base", "train_samples_per_s_nav-scene"}
    sampling = sampling_time(tmp_path / "nav-scene" / "last.pt", nav_data, step_counts=(4, 2))
    assert set(sampling) == {"sample_s_per_trajectory_4_steps", "sample_s_per_trajectory_2_steps"}
    assert all(v > 0 for d in (loader, training, sampling) for v in d.values())


def test_run_all_compares_the_loader_with_the_faster_stage(monkeypatch):
    monkeypatch.setattr(bench, "write_synthetic_dataset", lambda path, toy: path)
    monkeypatch.setattr(bench, "dataset_dir", lambda data, name: data / name)
    monkeypatch.setattr(bench, "loader_throughput", lambda data, cfg: {"loader_samples_per_s": 400.0})
    monkeypatch.setattr(bench, "train_throughput", lambda data, cfg, run, steps: {
        "train_samples_per_s_nav-base": 100.0, "train_samples_per_s_nav-scene": 40.0})
    monkeypatch.setattr(bench, "sampling_time", lambda checkpoint, data: {})
    result = bench.run_all(text_encoder="hash")
    assert result["loader_over_training"] == 4.0 and result["loader_at_least_5x_training"] is False
    assert result["loader_over_training_target"] == 5.0
    lenient = bench.run_all(text_encoder="hash", targets=BenchTargets(loader_over_training=3.0))
    assert lenient["loader_at_least_5x_training"] is True and lenient["loader_over_training_target"] == 3.0
