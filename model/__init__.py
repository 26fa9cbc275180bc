"""Thin torch package: shard datasets, diffusion core, navigation and interaction models."""
