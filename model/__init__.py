"""Thin torch package: the navigation diffusion models and what they need.

Modules: `config` (dataclass configs, presets), `data` (Loco-3D-FRONT pairs through the data
contract, batches, seeded step sampler), `floormap` (canonical-frame crops), `text` (frozen text
encoders), `diffusion` (network-independent Gaussian diffusion), `denoiser` (MDM-style
transformer), `nav` (navigation conditions and model assembly), `resnet` + `scene` (floor-map
branch), `train`, `sample`, `evaluate`, `checkpoint`, `synthetic` (toy shards). The full-body
and interaction models (paper §3.3-3.4) are not built yet.
"""
