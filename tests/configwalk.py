"""Walk a config tree: every leaf field's dotted path with its annotation (shared by the config tests)."""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel


def config_leaves(model: type[BaseModel], prefix: str = "") -> list[tuple[str, Any]]:
    """(dotted path, annotation) of every non-section field, depth first in declaration order."""
    out: list[tuple[str, Any]] = []
    for name, f in model.model_fields.items():
        ann = f.annotation
        if isinstance(ann, type) and issubclass(ann, BaseModel):
            out += config_leaves(ann, f"{prefix}{name}.")
        else:
            out.append((prefix + name, ann))
    return out
