"""Thin torch package: shard datasets, diffusion core, navigation and interaction models.

Modules: `config` (dataclass configs, presets), `shards` (manifest, Parquet), `data` (pairs,
batches, seeded step sampler), `floormap` (canonical-frame crops), `text` (frozen text encoders),
`diffusion` (network-independent Gaussian diffusion), `denoiser` (MDM-style transformer),
`nav` (navigation conditions and model assembly), `resnet` + `scene` (floor-map branch),
`train`, `sample`, `checkpoint`, `bench`, `synthetic` (toy shards), `cli`.
"""
