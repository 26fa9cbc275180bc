"""The full body (paper §3.3-3.4): the 268-d interaction vector's joints and conditions
(`joints`), its data (`data`), sampling under known values (`sampling`, `known_blend`,
`foot_planting`), lifting navigation trajectories (`lift`), interactions with a chair
(`interact`, `object_branch`), the goal and penetration objectives (`guidance`) and metrics
(`metrics`).

Imports `model.core` only (never `model.nav`).
"""
