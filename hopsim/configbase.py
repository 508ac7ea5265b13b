"""Base for every config section: strict, frozen pydantic models with a unit on every field.

Every field is declared with :func:`param`, which records a human description and a unit
(``"-"`` for dimensionless, ``"bool"``, ``"name"`` ...). ``tests/test_config.py`` checks that no
field is missing either, so the scenario reference stays complete. No float field accepts NaN or
±inf (``allow_inf_nan=False`` here, once for all sections; ``tests/test_errors_matrix.py`` walks
every float field to prove it).
"""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, ConfigDict, Field

MAX_SEED = 2**63 - 1  # seeds are non-negative int64 (numpy seeding, SQLite INTEGER)


class Section(BaseModel):
    """A config section: unknown keys are rejected, values are validated and immutable."""

    model_config = ConfigDict(extra="forbid", frozen=True, validate_default=True, allow_inf_nan=False)


def param(default: Any = ..., *, unit: str, doc: str, **constraints: Any) -> Any:
    """Declare a config field with its unit and description (``constraints``: ge, gt, le, lt...)."""
    if isinstance(default, type) or callable(default):
        return Field(default_factory=default, description=doc, json_schema_extra={"unit": unit}, **constraints)
    return Field(default, description=doc, json_schema_extra={"unit": unit}, **constraints)


def refuse_moved_keys(data: Any, moved: dict[str, str], prefix: str) -> Any:
    """A section's ``mode="before"`` check: a key that moved into a sub-section is an error naming the new
    key (``prefix`` + ``moved[key]``), not the generic "extra inputs are not permitted"."""
    if isinstance(data, dict):
        for key in data:
            if key in moved:
                raise ValueError(f"{key!r} moved: use {prefix}{moved[key]}")
    return data
