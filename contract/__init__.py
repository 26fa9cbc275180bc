"""The data contract between the dataset builds, the model and the pipelines.

One place for what a dataset on disk is: the table schemas (column, dtype, shape, doc) and the
schema version (`contract.tables`, `contract.schema`), the Parquet writer and checked reader
(`contract.parquet`), the manifest (`contract.manifest`), `open_dataset` (`contract.dataset`),
its errors (`contract.errors`) and the atomic file writes every writer uses
(`contract.atomic`). It imports nothing of ours but `motion`; every other package may import
it. `docs/schema.md` is generated from it (`python -m pipelines schema`).
"""
