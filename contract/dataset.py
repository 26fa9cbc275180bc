"""`open_dataset`: a finished build (its manifest, checked) and typed access to its tables."""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from contract.atomic import sha256_file
from contract.errors import DatasetError, SchemaVersionError
from contract.manifest import (
    MANIFEST_FORMAT,
    MANIFEST_NAME,
    Manifest,
    NormStats,
    manifest_name,
    read_manifest_json,
)
from contract.parquet import iter_table_batches, read_table_file
from contract.schema import TableSchema, version_accepted
from contract.tables import DATASETS, DatasetContract


@dataclass(frozen=True)
class BuiltDataset:
    """A built dataset: its folder, checked manifest and table schemas."""

    root: Path
    manifest: Manifest
    contract: DatasetContract
    manifest_path: Path

    @property
    def name(self) -> str:
        return self.manifest.dataset

    def schema(self, table: str) -> TableSchema:
        """The contract's schema of `table`."""
        return self.contract.table(table)

    def paths(self, table: str, split: str | None = None) -> list[Path]:
        """The table's shard files (optionally one split), in manifest order."""
        self.schema(table)
        if split is not None and split not in self.manifest.splits():
            raise DatasetError(f"{self.manifest_path}: no split {split!r} (has {self.manifest.splits()})")
        return [self.root / f.path for f in self.manifest.files(table, split)]

    def table(self, table: str, split: str | None = None, columns: Sequence[str] | None = None,
              filters: Any = None) -> pa.Table:
        """One table (optionally one split, some columns, pyarrow `filters`), shards concatenated
        in manifest order; every file's contract version and column types are checked."""
        schema = self.schema(table)
        parts = [read_table_file(path, schema, columns, filters) for path in self.paths(table, split)]
        if not parts:
            arrow = schema.arrow()
            fields = [arrow.field(c) for c in columns] if columns is not None else list(arrow)
            return pa.schema(fields, metadata=arrow.metadata).empty_table()
        return pa.concat_tables(parts)

    def source_folder(self, key: str, data_root: Path | None = None) -> Path:
        """A source folder the build recorded (`manifest.extra[key]`, e.g. "future"): as recorded
        (relative paths are relative to where the build ran), else, when the data moved or the
        build ran elsewhere, `<data root>/sources/<its name>` (data root: the dataset folder's
        parent unless given). DatasetError naming both when neither is there."""
        if key not in self.manifest.extra:
            raise DatasetError(f"{self.manifest_path}: records no {key!r} source folder")
        recorded = Path(self.manifest.extra[key])
        fallback = Path(data_root if data_root is not None else self.root.parent) / "sources" / recorded.name
        for candidate in (recorded, fallback):
            if candidate.is_dir():
                return candidate
        raise DatasetError(f"{self.manifest_path}: its {key} folder {recorded} is not there (nor {fallback})")

    def iter_batches(self, table: str, split: str | None, columns: Sequence[str]) -> Iterator[tuple[Path, pa.RecordBatch]]:
        """`columns` of the table's shards one row group at a time, with the file each came from."""
        return iter_table_batches(self.paths(table, split), self.schema(table), columns)

    def row(self, table: str, **equals: Any) -> dict[str, Any]:
        """The first row whose columns equal `equals` (e.g. `sample_id="..."`); KeyError if none."""
        expression = None
        for name, value in equals.items():
            term = pc.field(name) == value
            expression = term if expression is None else expression & term
        found = self.table(table, filters=expression)
        if found.num_rows == 0:
            wanted = ", ".join(f"{k}={v!r}" for k, v in equals.items())
            raise KeyError(f"{self.root / table}: no row with {wanted}")
        return found.slice(0, 1).to_pylist()[0]

    def norm_stats(self, name: str) -> NormStats:
        """The manifest's normalisation statistics of `name`, checked."""
        return self.manifest.norm_stats(name, str(self.manifest_path))

    def verify(self) -> None:
        """Check every listed shard file against its row count and sha256; DatasetError lists
        every missing or changed file."""
        problems = []
        for files in self.manifest.tables.values():
            for shard in files:
                path = self.root / shard.path
                if not path.is_file():
                    problems.append(f"{path}: missing")
                elif sha256_file(path) != shard.sha256:
                    problems.append(f"{path}: sha256 differs from the manifest")
                elif pq.ParquetFile(path).metadata.num_rows != shard.rows:
                    problems.append(f"{path}: row count differs from the manifest")
        if problems:
            raise DatasetError(f"{self.manifest_path}: dataset does not match its manifest:\n  " + "\n  ".join(problems))


def open_dataset(path: Path, dataset: str | None = None, *, stage: str = "", verify: bool = False,
                 contract: DatasetContract | None = None) -> BuiltDataset:
    """Open a finished build (or one finished stage of a staged build).

    Args:
        path: the dataset folder (holding `manifest.json`).
        dataset: if given, the dataset it must be (e.g. "loco3dfront").
        stage: read the stage manifest `_manifest.<stage>.json` instead.
        verify: also check every shard's row count and sha256.
        contract: the tables of a dataset that is not one of `contract.tables.DATASETS`.

    Raises:
        DatasetError: no or unreadable manifest, another dataset, unknown layout; shards that do
            not match (with `verify`).
        SchemaVersionError: data of a contract version this reader does not accept.
    """
    root = Path(path)
    manifest_path = root / manifest_name(stage)
    data = read_manifest_json(manifest_path)
    found = data.get("manifest_format")
    if found != MANIFEST_FORMAT:
        raise DatasetError(f"{manifest_path}: manifest_format {found!r}, this reader handles {MANIFEST_FORMAT}")
    name = data.get("dataset")
    known = {contract.name: contract} if contract is not None else DATASETS
    if name not in known or (dataset is not None and name != dataset):
        expected = repr(dataset) if dataset is not None else f"one of {sorted(known)}"
        raise DatasetError(f"{manifest_path}: dataset {name!r}, expected {expected}")
    version, since = str(data.get("schema_version")), known[name].since
    if not version_accepted(version, since):
        raise SchemaVersionError(f"{manifest_path}: written with schema version {version!r}, this reader expects "
                                 f"{since!r}; rebuild the dataset with this version of the toolkit")
    try:
        manifest = Manifest.from_json(data)
    except (KeyError, TypeError, ValueError) as exc:
        raise DatasetError(f"{manifest_path}: malformed manifest ({type(exc).__name__}: {exc})") from exc
    opened = BuiltDataset(root, manifest, known[name], manifest_path)
    if verify:
        opened.verify()
    return opened


def dataset_dir(data: Path, name: str) -> Path:
    """`DATA/<name>`, the folder a build of `name` writes under the data root `data`; DatasetError
    with what to do if it holds no finished build."""
    folder = Path(data) / name
    if not (folder / MANIFEST_NAME).is_file():
        hint = (f"; {data} itself is a dataset folder: pass the folder that holds it"
                if (Path(data) / MANIFEST_NAME).is_file() else "; run `make datasets` (or the build) first")
        raise DatasetError(f"{folder}: no {MANIFEST_NAME}{hint}")
    return folder
