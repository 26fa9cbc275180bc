"""`docs/schema.md`, generated from the contract's tables (`python -m pipelines schema`)."""

from __future__ import annotations

from contract.schema import SCHEMA_VERSION, Column
from contract.tables import DATASETS


def _type_text(column: Column) -> str:
    if column.shape is None:
        return str(column.dtype)
    return f"{column.dtype}[{column.shape_text()}]"


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("<", "&lt;").replace("\n", " ")


def schema_markdown() -> str:
    """The whole contract as Markdown: per dataset, per table, one row per column."""
    lines = [
        "# Data contract",
        "",
        f"Generated from `contract/tables.py` by `python -m pipelines schema`; do not edit. Schema version "
        f"**{SCHEMA_VERSION}**.",
        "",
        "A dataset folder holds `manifest.json` and `<table>/<split>-<i:05d>-of-<n:05d>.parquet`. Arrays are "
        "stored row-major; a shape names another column of the same row (`num_frames`: that many frames) or "
        "`?` (the stored length). Fixed shapes are Arrow fixed-size lists. Every Parquet field carries its "
        "`doc` and `shape` (JSON) in the field metadata, and every file the schema version, dataset and table "
        "in its schema metadata.",
    ]
    for contract in DATASETS.values():
        lines += ["", f"## `{contract.name}`: {contract.doc}"]
        if contract.stats:
            stats = ", ".join(f"`{name}` ({s.table}.{s.column}, {s.dim}-d)" for name, s in contract.stats)
            lines += ["", f"Normalisation statistics in the manifest (train split): {stats}."]
        for table in contract.tables:
            key = ", ".join(f"`{name}`" for name in table.key)
            lines += ["", f"### `{table.name}`", "",
                      f"{table.doc[0].upper()}{table.doc[1:]}; key {key}; columns as of version {table.since}.", "",
                      "| column | type | doc |", "|---|---|---|"]
            lines += [f"| `{c.name}` | {_type_text(c)} | {_cell(c.doc)} |" for c in table.columns]
    return "\n".join(lines) + "\n"
