"""Settings as frozen dataclass trees: one override mechanism, one TOML reader and writer.

The cartilage parameters (:class:`~cargen_fe.cartilage.params.HipParams`) and the FEBio load
case (:class:`~cargen_fe.febio.scenario.Scenario`) are both trees of small frozen dataclasses
whose ``__post_init__`` checks their values. Everything that changes them goes through
:func:`override` with dotted keys, ``{"head.delta": 4.5, "load.displacement": 0.5}``:
a TOML file given by the user (:func:`load_toml_overrides` flattens its tables to such keys),
the ``--set SECTION.KEY=VALUE`` flags, and the CLI's named flags. :func:`to_toml` writes a
tree back as TOML that reads back equal.

Examples
--------
>>> from cargen_fe.cartilage.params import CartilageParams
>>> override(CartilageParams(), {"head.delta": "4.5"}).head.delta
4.5

A tree may name some sections otherwise in files and messages: its ``section_aliases``
property maps those names to the fields (the cartilage parameters' joint-named sections, the
shoulder's ``humeral`` for its ``head``); both names are accepted, the alias is written.
"""

from __future__ import annotations

import dataclasses
import math
import os
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any, ClassVar, TypeVar

from .errors import InputError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - python 3.10
    import tomli as tomllib

__all__ = ["override", "sections", "load_toml_overrides", "to_toml", "toml_value",
           "parse_assignment", "Section", "check_ranges", "THICKNESS_MODELS",
           "BONE_MESH_MODES"]

T = TypeVar("T")

#: Thickness models (see :mod:`cargen_fe.cartilage.thickness`).
THICKNESS_MODELS = ("taper", "paper", "congruent")
#: ``bone_mesh.mode`` values: adapt the bones to a size field, or keep the segmentation's.
BONE_MESH_MODES = ("graded", "full")

_POSITIVE = {"delta", "curvature_radius", "thickness_factor", "growth_limit", "reach",
             "bandwidth", "max_gap", "target_gap", "max_move", "joint_size", "far_size",
             "growth", "tolerance", "smoothing", "seed_area"}
_NON_NEGATIVE = {"trim_width", "extrusion_trim_width", "rim_thickness", "clearance",
                 "contact_tolerance", "rim_width", "touch_gap", "rings", "joint_distance"}
_ANGLES = {"facing_angle", "sliver_angle", "sphere_angle", "face_angle"}
_FRACTIONS = {"valley_fraction", "max_touch_fraction", "sphere_tolerance"}


def check_ranges(obj: Any) -> None:
    """Range checks shared by the parameter sections (raise InputError naming the value)."""
    section = obj.SECTION
    for f in dataclasses.fields(obj):
        v = getattr(obj, f.name)
        where = f"parameter {section}.{f.name}"
        if v is None:
            continue
        if isinstance(v, float) and math.isnan(v):
            raise InputError(f"{where} is NaN")
        if f.name in _POSITIVE and v <= 0:
            raise InputError(f"{where} must be positive, got {v}")
        if f.name in _NON_NEGATIVE and v < 0:
            raise InputError(f"{where} must be >= 0, got {v}")
        if f.name in _ANGLES and not 0 < v <= 180:
            raise InputError(f"{where} must be in (0, 180] degrees, got {v}")
        if f.name in _FRACTIONS and not 0 < v < 1:
            raise InputError(f"{where} must lie between 0 and 1, got {v}")
        if f.name == "blend_order" and v not in (1, 2, 3):
            raise InputError(f"{where} must be 1, 2 or 3, got {v}")
        if f.name == "curvature_measure" and v not in ("mean", "gaussian", "max", "min"):
            raise InputError(f"{where} must be mean, gaussian, max or min, got {v!r}")
        if f.name == "model" and v not in THICKNESS_MODELS:
            raise InputError(f"{where} must be one of {', '.join(THICKNESS_MODELS)}, got {v!r}")
        if f.name == "sectors" and v < 8:
            raise InputError(f"{where} must be at least 8, got {v}")
        if f.name == "max_iterations" and v < 1:
            raise InputError(f"{where} must be at least 1, got {v}")
        if f.name == "snap" and not 0 < v <= 0.5:
            raise InputError(f"{where} must lie in (0, 0.5], got {v}")
        if f.name == "mode" and v not in BONE_MESH_MODES:
            raise InputError(f"{where} must be {' or '.join(BONE_MESH_MODES)}, got {v!r}")


@dataclasses.dataclass(frozen=True)
class Section:
    """A parameter section: its values are range-checked when it is made
    (:func:`check_ranges`, by key name)."""

    SECTION: ClassVar[str] = ""

    def __post_init__(self) -> None:
        check_ranges(self)


_TRUE = {"true", "yes", "on", "1"}
_FALSE = {"false", "no", "off", "0"}


def sections(obj: Any) -> dict[str, type]:
    """The dataclass-valued fields of a settings tree: ``{name: section class}``."""
    return {f.name: type(getattr(obj, f.name)) for f in dataclasses.fields(obj)
            if dataclasses.is_dataclass(getattr(obj, f.name))}


def _aliases(obj: Any) -> dict[str, str]:
    """Alias -> field of the sections a tree names otherwise (see the module docstring)."""
    return dict(getattr(obj, "section_aliases", None) or {})


def _shown(obj: Any) -> dict[str, str]:
    """Field -> the name a section goes by in files and messages."""
    return {v: k for k, v in _aliases(obj).items()}


def _number(text: str) -> float:
    t = text.strip().lower()
    if t in ("inf", "+inf", "infinity"):
        return math.inf
    if t in ("-inf", "-infinity"):
        return -math.inf
    return float(t)


def _coerce(where: str, current: Any, value: Any) -> Any:
    """``value`` as the type of the field's current value (strings are parsed).

    A field whose current value is ``None`` is an optional number (a value derived from the
    data unless given): ``"auto"``, ``"none"`` or ``""`` keep it unset, anything else must
    be a number.
    """
    if current is None:
        if value is None or (isinstance(value, str)
                             and value.strip().lower() in {"auto", "none", ""}):
            return None
        try:
            if isinstance(value, bool):
                raise ValueError
            return float(value) if not isinstance(value, str) else _number(value)
        except (TypeError, ValueError):
            raise InputError(f"{where} = {value!r}: need a number (or auto)") from None
    try:
        if isinstance(current, bool):
            if isinstance(value, bool):
                return value
            if isinstance(value, str) and value.strip().lower() in _TRUE | _FALSE:
                return value.strip().lower() in _TRUE
            raise ValueError
        if isinstance(current, int):
            if isinstance(value, bool):
                raise ValueError
            if isinstance(value, int):
                return value
            if isinstance(value, float) and value.is_integer():
                return int(value)
            if isinstance(value, str):
                return int(value.strip())
            raise ValueError
        if isinstance(current, float):
            if isinstance(value, bool):
                raise ValueError
            if isinstance(value, (int, float)):
                return float(value)
            if isinstance(value, str):
                return _number(value)
            raise ValueError
        if isinstance(current, tuple):
            if isinstance(value, str):
                value = [_number(x) for x in value.strip().strip("[]()").split(",") if x.strip()]
            if not isinstance(value, (list, tuple)):
                raise ValueError
            return tuple(value)
        if isinstance(current, str):
            if not isinstance(value, str):
                raise ValueError
            return value
    except (TypeError, ValueError):
        kind = {bool: "true or false", int: "an integer", float: "a number",
                tuple: "a list", str: "a string"}.get(type(current), type(current).__name__)
        raise InputError(f"{where} = {value!r}: need {kind}") from None
    return value


def override(obj: T, values: Mapping[str, Any], *, what: str = "setting") -> T:
    """A copy of a settings tree with dotted keys replaced.

    Parameters
    ----------
    obj : frozen dataclass
        A tree of frozen dataclasses (sections), optionally with plain top-level fields.
    values : mapping of str to value
        ``"SECTION.KEY"`` (or ``"KEY"`` for a top-level plain field) to the new value; a
        string is parsed as the field's type (``"4.5"``, ``"inf"``, ``"true"``, ``"0,0,-1"``).
    what : str
        What the tree is, for messages (``"parameter"``, ``"scenario"``).

    Returns
    -------
    The same type as ``obj``; each changed section is rebuilt, so its checks run.

    Raises
    ------
    InputError
        Unknown sections or keys (with the known ones), values of the wrong type or out of
        range.
    """
    if not values:
        return obj
    secs = sections(obj)
    alias, shown = _aliases(obj), _shown(obj)
    names = [shown.get(s, s) for s in secs]
    plain = {f.name for f in dataclasses.fields(obj)} - set(secs)  # type: ignore[arg-type]
    grouped: dict[str, dict[str, Any]] = {}
    top: dict[str, Any] = {}
    for key, value in values.items():
        if "." not in key:
            if key not in plain:
                hint = f"; use SECTION.KEY with a section of {', '.join(names)}" if secs else ""
                raise InputError(f"{what} {key!r}: unknown{hint}")
            top[key] = _coerce(f"{what} {key}", getattr(obj, key), value)
            continue
        section, name = key.split(".", 1)
        section = alias.get(section, section)
        if section not in secs:
            raise InputError(f"{what} {key!r}: unknown section {key.split('.', 1)[0]!r} "
                             f"(sections: {', '.join(names)})")
        grouped.setdefault(section, {})[name] = value
    changes: dict[str, Any] = dict(top)
    for section, items in grouped.items():
        cur = getattr(obj, section)
        label = shown.get(section, section)
        known = {f.name for f in dataclasses.fields(cur)}
        unknown = sorted(set(items) - known)
        if unknown:
            raise InputError(f"{what} [{label}]: unknown key(s) {', '.join(unknown)}; known: "
                             f"{', '.join(sorted(known))}")
        optional = {f.name for f in dataclasses.fields(cur) if "None" in str(f.type)}
        new = {k: _coerce(f"{what} {label}.{k}", None if k in optional else getattr(cur, k), v)
               for k, v in items.items()}
        try:
            changes[section] = dataclasses.replace(cur, **new)
        except InputError as exc:  # the section's own checks name it by its field
            if label == section:
                raise
            raise InputError(str(exc).replace(f" {section}.", f" {label}.")) from None
    return dataclasses.replace(obj, **changes)  # type: ignore[type-var]


def parse_assignment(text: str) -> tuple[str, str]:
    """``"SECTION.KEY=VALUE"`` -> ``("SECTION.KEY", "VALUE")`` (the ``--set`` syntax)."""
    key, sep, value = text.partition("=")
    if not sep or "." not in key or not key.strip() or not value.strip():
        raise InputError(f"--set {text!r}: use SECTION.KEY=VALUE, e.g. head.delta=4.5")
    return key.strip(), value.strip()


def _flatten(data: Mapping[str, Any], where: str) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in data.items():
        if isinstance(value, dict):
            for k, v in value.items():
                if isinstance(v, dict):
                    raise InputError(f"{where}: [{key}.{k}] nests too deep")
                out[f"{key}.{k}"] = v
        else:
            out[key] = value
    return out


def load_toml_overrides(path: str | os.PathLike[str] | None = None, *, text: str | None = None,
                        where: str | None = None) -> dict[str, Any]:
    """Read a TOML file (or ``text``) as dotted overrides: tables become ``SECTION.KEY``.

    Raises
    ------
    InputError
        The file is missing, unreadable or not valid TOML (naming the file).
    """
    if text is None:
        if path is None:
            raise ValueError("give a path or text")
        p = Path(path)
        where = where or str(p)
        try:
            text = p.read_text(encoding="utf-8")
        except FileNotFoundError:
            raise InputError(f"{p}: file not found") from None
        except (OSError, UnicodeDecodeError) as exc:
            raise InputError(f"{p}: cannot read: {exc}") from None
    where = where or "<toml>"
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{where}: not valid TOML ({exc})") from None
    return _flatten(data, where)


def toml_value(v: Any) -> str:
    """One TOML value: booleans, integers, floats (``inf`` too), strings, lists."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        r = repr(v)
        return r if ("." in r or "e" in r or "n" in r) else r + ".0"
    if isinstance(v, str):
        esc = v.replace("\\", "\\\\").replace('"', '\\"')
        return f'"{esc}"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def to_toml(obj: Any, header: str = "", notes: Mapping[str, str] | None = None) -> str:
    """A settings tree as TOML text: top-level plain fields, then one table per section.

    Parameters
    ----------
    obj : frozen dataclass
    header : str
        Comment lines put first (each line gets ``# ``).
    notes : mapping, optional
        ``"SECTION.KEY"`` -> a comment written after that value (for example where the value
        came from).
    """
    notes = notes or {}
    lines = [f"# {h}" if h else "#" for h in header.splitlines()]
    secs = sections(obj)
    shown = _shown(obj)
    for f in dataclasses.fields(obj):
        if f.name not in secs:
            lines.append(f"{f.name} = {toml_value(getattr(obj, f.name))}")
    for field_name in secs:
        name = shown.get(field_name, field_name)
        lines.append("")
        lines.append(f"[{name}]")
        sec = getattr(obj, field_name)
        for f in dataclasses.fields(sec):
            value = getattr(sec, f.name)
            note = notes.get(f"{name}.{f.name}")
            if value is None:  # an optional value left unset: TOML has no null
                lines.append(f"# {f.name} = (not set{': ' + note if note else ''})")
                continue
            line = f"{f.name} = {toml_value(value)}"
            lines.append(f"{line}  # {note}" if note else line)
    return "\n".join(lines) + "\n"
