"""Frozen result records and their JSON-able form: one converter behind every ``to_dict``.

:class:`Record` is a mixin for frozen dataclasses (reports, measures, options): its
``to_dict()`` gives the fields in order, then the properties named in ``JSON_EXTRA``, with
numpy arrays and scalars as Python lists and numbers, paths as strings, tuples as lists and
nested records as dicts (:func:`jsonable`).

Examples
--------
>>> from dataclasses import dataclass
>>> @dataclass(frozen=True)
... class Pair(Record):
...     a: int
...     b: tuple = (1, 2)
>>> Pair(3).to_dict()
{'a': 3, 'b': [1, 2]}
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np

__all__ = ["Record", "jsonable"]


def jsonable(value: Any) -> Any:
    """``value`` as plain JSON types (dicts, lists, str, int, float, bool, None)."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        out = {f.name: jsonable(getattr(value, f.name)) for f in dataclasses.fields(value)}
        for name in getattr(value, "JSON_EXTRA", ()):
            out[name] = jsonable(getattr(value, name))
        return out
    if hasattr(value, "to_dict") and not isinstance(value, type):
        return value.to_dict()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    if isinstance(value, Mapping):
        return {k: jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    return value


class Record:
    """Mixin: ``to_dict()`` is :func:`jsonable` of the record (see the module docstring)."""

    JSON_EXTRA: ClassVar[tuple[str, ...]] = ()

    def to_dict(self) -> dict[str, Any]:
        out = jsonable(self)
        assert isinstance(out, dict)
        return out
