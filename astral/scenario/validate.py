"""Validating a raw scenario mapping against the schema: every problem at once, each with
its key path and what is allowed (ScenarioError). The loader reads files into mappings and
calls this; the scan expansion and the checks call it per case."""
from __future__ import annotations

from pydantic import ValidationError

from ..errors import ScenarioError
from .convert import Scenario
from .schema import EXCLUSIVE, ScenarioModel, _allowed_keys, _Problems
from ..yamlread import excerpt


def _loc_str(loc):
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out


def _clean_loc(loc):
    # pydantic adds discriminator/type tags such as 'literal[...]' or 'function-after[...]'
    return tuple(p for p in loc if not (isinstance(p, str) and ("[" in p and "]" in p)))


_TYPE_WANTED = {"float_type": "a number", "int_type": "a whole number (a valid integer)",
                "int_from_float": "a whole number (a valid integer)",
                "bool_type": "true or false", "string_type": "text", "list_type": "a list [...]",
                "dict_type": "a mapping {key: value}", "model_type": "a mapping {key: value}",
                "date_type": "a date YYYY-MM-DD"}


def _what(v):
    """A short description of a YAML value for a type message."""
    if isinstance(v, bool):
        return f"{str(v).lower()} (a boolean)"
    if v is None:
        return "null (nothing)"
    if isinstance(v, str):
        return f"the text {excerpt(v)}"
    if isinstance(v, dict):
        return "a mapping"
    if isinstance(v, list):
        return "a list"
    return excerpt(v)


def _type_message(typ, value):
    msg = f"expected {_TYPE_WANTED[typ]}, got {_what(value)}"
    if typ in ("float_type", "int_type") and isinstance(value, str):
        try:
            float(value)
        except ValueError:
            pass
        else:
            msg += ("; quoted or written without a decimal point (YAML 1.1 reads 1e-9 as text): "
                    "write 1.0e-9, 100, 0.5")
    return msg


def _pydantic_problems(exc: ValidationError):
    out = []
    for err in exc.errors():
        loc = _clean_loc(err["loc"])
        typ = err["type"]
        ctx = err.get("ctx") or {}
        cause = ctx.get("error")
        if isinstance(cause, _Problems):
            for k, m in cause.problems:
                out.append((k, m))
            continue
        if typ == "extra_forbidden":
            allowed = _allowed_keys(loc[:-1])
            msg = "unknown key" + (f"; allowed here: {', '.join(allowed)}" if allowed else "")
        elif typ == "missing":
            msg = "required key is missing"
        elif typ == "value_error":
            msg = str(cause) if cause is not None else err["msg"]
        elif typ in _TYPE_WANTED:
            msg = _type_message(typ, err.get("input"))
        elif typ == "literal_error":
            msg = f"{excerpt(err['input'])} is not allowed; expected {ctx.get('expected')}"
        elif typ in ("greater_than", "greater_than_equal", "less_than", "less_than_equal"):
            msg = f"{excerpt(err['input'])} is out of range: {err['msg'].lower()}"
        elif typ == "string_pattern_mismatch":
            msg = (f"{excerpt(err['input'])} is not allowed; use letters, digits, '-', '_' and '.' "
                   "(not first)")
        elif typ == "finite_number":
            msg = "must be a finite number"
        elif typ in ("string_too_long", "too_long", "string_too_short", "too_short"):
            msg = f"{err['msg']} (got {excerpt(err.get('input'))})"
        else:
            msg = f"{err['msg']} (got {excerpt(err.get('input'))})"
        out.append((_loc_str(loc), msg))
    return out


def _raw_exclusive_problems(data):
    """'Give only one of' problems read off the raw mapping, so that they are reported
    together with field errors (pydantic skips cross-field checks when a field fails)."""
    out = []
    for sec, names in EXCLUSIVE.items():
        d = data.get(sec)
        if isinstance(d, dict):
            present = [n for n in names if d.get(n) is not None]
            if len(present) > 1:
                out.append((sec, f"give only one of {', '.join(names)} (found {', '.join(present)})"))
    return out


def validate_mapping(data, path="<scenario>"):
    """Validate a raw mapping; returns a Scenario or raises ScenarioError with all problems."""
    try:
        model = ScenarioModel.model_validate(data)
    except ValidationError as exc:
        problems = _pydantic_problems(exc)
        seen = {k for k, _ in problems}
        problems += [pm for pm in _raw_exclusive_problems(data) if pm[0] not in seen]
        raise ScenarioError(path, problems) from None
    except _Problems as exc:
        raise ScenarioError(path, exc.problems) from None
    return Scenario(model=model, raw=data, path=str(path))
