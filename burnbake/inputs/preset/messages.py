"""A pydantic ValidationError turned into one line: ``<file>: <dotted.key>: <what was
expected>, got <value>`` (a --set override that caused it is named instead of the file)."""

import difflib
from typing import Any, Sequence

from pydantic import BaseModel, ValidationError

from burnbake.base.errors import InputError

from burnbake.inputs.preset.schema import Preset, _fmt, _is_model, _unwrap


def _dotted(loc: Sequence[Any]) -> str:
    out = ""
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out


_EXPECTED = {
    "float_type": "expected a number",
    "float_parsing": "expected a number",
    "finite_number": "expected a finite number",
    "int_type": "expected an integer",
    "int_parsing": "expected an integer",
    "int_from_float": "expected an integer",
    "string_type": "expected a string",
    "string_too_short": "expected a non-empty string",
    "model_type": "expected a mapping of keys",
    "model_attributes_type": "expected a mapping of keys",
    "dict_type": "expected a mapping of keys",
    "tuple_type": "expected a list",
    "list_type": "expected a list",
    "bool_type": "expected true or false",
}


def _model_at(loc: Sequence[Any], root: type[BaseModel] | None = None) -> type[BaseModel] | None:
    tp: Any = root or Preset
    for part in loc:
        if isinstance(part, int):
            continue  # already descended into the element type
        field = tp.model_fields.get(part) if _is_model(tp) else None
        if field is None:
            return None
        tp = _unwrap(field.annotation)
    return tp if _is_model(tp) else None


def _error_message(err: dict, root: type[BaseModel] | None = None) -> tuple[tuple, str]:
    """(loc, message) of one pydantic error in a document validated as ``root`` (a Preset)."""
    loc, kind, ctx = tuple(err["loc"]), err["type"], err.get("ctx") or {}
    if kind == "extra_forbidden":
        model = _model_at(loc[:-1], root)
        allowed = list(model.model_fields) if model else []
        close = difflib.get_close_matches(str(loc[-1]), allowed, n=1, cutoff=0.6)
        if close:
            return loc, f"unknown key (did you mean '{close[0]}'?)"
        return loc, f"unknown key (expected one of: {', '.join(allowed)})"
    if kind == "missing":
        return loc, "expected this key, got nothing (it is required)"
    if "key" in ctx:  # a cross-field check that names its own key
        return tuple(ctx["key"].split(".")), err["msg"]
    if kind in ("out_of_range", "triple", "exclusive", "box_order", "range_order", "empty_set",
                "selector", "front", "frames", "overrides", "exports"):  # each says what it got
        return loc, err["msg"]
    got = _fmt(err.get("input"))
    if kind == "literal_error":
        return loc, f"expected {ctx.get('expected')}, got {got}"
    if kind == "too_long":
        return loc, f"expected at most {ctx.get('max_length')} items, got {ctx.get('actual_length')}"
    if kind in _EXPECTED:
        return loc, f"{_EXPECTED[kind]}, got {got}"
    msg = err["msg"]
    return loc, f"{msg[:1].lower()}{msg[1:]}, got {got}"


def _first_error(exc: ValidationError) -> dict:
    """The error to report: the first, unless a misspelt key explains a missing one better."""
    errors = exc.errors(include_url=False)
    err = errors[0]
    if err["type"] == "missing":  # "mn" for "min"
        parent = tuple(err["loc"][:-1])
        err = next((e for e in errors if e["type"] == "extra_forbidden" and tuple(e["loc"][:-1]) == parent), err)
    return err


def _to_input_error(exc: ValidationError, label: str, overrides: Sequence[tuple]) -> InputError:
    loc, message = _error_message(_first_error(exc))
    for path in reversed(overrides):
        # the error is inside what the override set, or at a key it added (--set heaat.x=1)
        if loc[: len(path)] == path or (loc and path[: len(loc)] == loc):
            rest = _dotted(loc) if len(loc) > len(path) else ""
            return InputError(f"--set {_dotted(path)}", f"{rest}: {message}" if rest else message)
    return InputError(f"{label}: {_dotted(loc)}" if loc else label, message)
