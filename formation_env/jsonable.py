"""Turn results into values :func:`json.dumps` writes as strict JSON."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any

__all__ = ["json_ready"]


def json_ready(value: Any) -> Any:
    """``value`` with NaN and infinities as ``None``, and containers as JSON ones.

    Dataclass instances become dicts of their public fields, tuples lists,
    sets sorted lists, numpy scalars Python numbers; mappings keep their keys.

    Example:
        >>> json_ready({"a": float("nan"), "b": (1, 2.5), "c": frozenset({3, 2})})
        {'a': None, 'b': [1, 2.5], 'c': [2, 3]}
    """
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {
            f.name: json_ready(getattr(value, f.name))
            for f in dataclasses.fields(value)
            if not f.name.startswith("_")
        }
    if isinstance(value, Mapping):
        return {k: json_ready(v) for k, v in value.items()}
    if isinstance(value, set | frozenset):
        return [json_ready(v) for v in sorted(value)]
    if isinstance(value, list | tuple):
        return [json_ready(v) for v in value]
    if hasattr(value, "item") and callable(value.item):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value
