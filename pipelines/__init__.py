"""Orchestration: dataset builds (local pool or Ray), training, sampling, evaluation, benchmarks."""
