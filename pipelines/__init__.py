"""Orchestration: dataset builds (local pool or Ray), training, sampling, generation, evaluation,
benchmarks, the viewer, and the one command line.

Sub-packages, from the bottom up:
- `pipelines.build`: the build executor (shard plan, process pool or Ray, resume, markers,
  manifests, statistics, summaries) and the two dataset builds (`make datasets`).
- `pipelines.train` (`make train`), `pipelines.generation` (`generate`, `generate-batch`),
  `pipelines.evaluation` (`make eval`), `pipelines.bench` (`make bench`), `pipelines.viewer`
  (`view`): they may use `pipelines.build` and the helpers `pipelines.checks` (argument checks,
  `UsageError`), `pipelines.progress` (shard bars) and `pipelines.jobs` (a stage's jobs in worker
  processes under one bar).
- `pipelines.cli`: the command-line faces (`python -m pipelines`); the only modules that parse
  arguments (import argparse), and none of the others imports them.
"""
