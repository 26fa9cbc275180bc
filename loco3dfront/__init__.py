"""Loco-3D-FRONT: locomotion placed collision-free in 3D-FRONT-style rooms."""
