"""`make bench`: every stage measured, one JSON file per benchmark under `bench/`.

Each benchmark times its fast path and, where the issue asks for one, a straightforward baseline
in the same run (the machines are shared and noisy: compare within a file, not across runs).
The targets the numbers are compared with are `BenchTargets`, recorded beside them.
"""

from pipelines.bench.run import BENCHMARKS, run_benchmarks
from pipelines.bench.targets import BenchTargets

__all__ = ["BENCHMARKS", "BenchTargets", "run_benchmarks"]
