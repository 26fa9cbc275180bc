"""Navigation (paper §3.3): root trajectories from a text, a start, a goal and a floor map.

`network` assembles the model (base and floor-map branch: `scene`, `resnet`), `data` reads the
Loco-3D-FRONT pairs and `floormap` their crops, `sample` generates a split, `trajectory` one
trajectory with the test-time controls, `guidance` holds J_g and J_c, `paths` shortest routes
on a walkable grid, `goals` the approach to a seat, `metrics` Table 1's trajectory part.

Imports `model.core` only (never `model.body`).
"""
