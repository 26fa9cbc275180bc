"""3D-FUTURE `model_info.json`: one entry per model; its `model_id` is what 3D-FRONT furniture calls `jid`."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from loco3dfront.jsonio import read_json


class ModelInfoError(ValueError):
    """`model_info.json` is unreadable or malformed; the message names the file."""


@dataclass(frozen=True)
class ModelEntry:
    """One 3D-FUTURE model's labels."""

    model_id: str
    category: str | None
    super_category: str | None
    style: str | None = None
    theme: str | None = None
    material: str | None = None


@dataclass(frozen=True)
class ModelInfo:
    """The labels of all models, by `model_id`."""

    entries: dict[str, ModelEntry]
    path: Path | None = None

    @classmethod
    def load(cls, path: Path) -> ModelInfo:
        """Read `model_info.json` (a list of {model_id, super-category, category, ...})."""
        path = Path(path)
        raw = read_json(path, ModelInfoError, "model info")
        if not isinstance(raw, list):
            raise ModelInfoError(f"{path}: expected a JSON list of models, got {type(raw).__name__}")
        entries: dict[str, ModelEntry] = {}
        for index, item in enumerate(raw):
            if not isinstance(item, dict) or not isinstance(item.get("model_id"), str):
                raise ModelInfoError(f"{path}: entry {index} has no string 'model_id'")
            entries[item["model_id"]] = ModelEntry(
                model_id=item["model_id"],
                category=item.get("category"),
                super_category=item.get("super-category"),
                style=item.get("style"),
                theme=item.get("theme"),
                material=item.get("material"),
            )
        return cls(entries=entries, path=path)

    @classmethod
    def for_future_dir(cls, future_dir: Path) -> ModelInfo:
        """Read `<future_dir>/model_info.json`."""
        return cls.load(Path(future_dir) / "model_info.json")

    def get(self, model_id: str) -> ModelEntry | None:
        """The entry of a model, or None when it is not listed."""
        return self.entries.get(model_id)

    def to_json(self) -> list[dict[str, str | None]]:
        """The entries in the `model_info.json` layout."""
        return [
            {
                "model_id": e.model_id,
                "super-category": e.super_category,
                "category": e.category,
                "style": e.style,
                "theme": e.theme,
                "material": e.material,
            }
            for e in self.entries.values()
        ]
