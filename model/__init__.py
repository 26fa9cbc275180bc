"""Thin torch package: the navigation and full-body diffusion models of TeSMo and what they need.

Sub-packages, from the bottom up (an import may point down or sideways only where said):
- `model.core`: what every model shares: configs, the diffusion process, the denoiser, the
  ControlNet pattern, text encoders, checkpoint files, the guidance mechanism, seeds, batches.
- `model.nav`: the navigation root-trajectory models (paper §3.3) and their data, floor maps,
  sampling, walking paths and metrics. Imports `model.core` only.
- `model.body`: the full-body base, lifting, the object-aware interaction branch (§3.4) and their
  data, sampling, guidance objectives and metrics. Imports `model.core` only.
- `model.evaluator`: the text-motion evaluator (FID, R-precision). Imports `model.core` and the
  body's motion loading.
- `model.stages`: the trainable stages tied together: what each reads and builds, the training
  loop, a stage rebuilt from its checkpoint. May import all of the above.
- `model.synthetic`: tiny procedural datasets for tests and benchmarks.

`model.nav` and `model.body` never import each other (tests/test_import_graph.py).
"""
