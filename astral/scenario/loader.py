"""Reading a scenario file: YAML (safe, duplicate keys refused) -> a validated Scenario,
every problem reported at once with the file, the key path and what is allowed."""
from __future__ import annotations

from pathlib import Path

import yaml
from pydantic import ValidationError

from ..errors import ScenarioError
from .convert import Scenario
from .schema import EXCLUSIVE, ScenarioModel, _allowed_keys, _Problems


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
        elif typ == "literal_error":
            msg = f"{err['input']!r} is not allowed; expected {ctx.get('expected')}"
        elif typ in ("greater_than", "greater_than_equal", "less_than", "less_than_equal"):
            msg = f"{err['input']!r} is out of range: {err['msg'].lower()}"
        elif typ == "string_pattern_mismatch":
            msg = f"{err['input']!r} is not allowed; use letters, digits, '-', '_' and '.' only"
        elif typ == "finite_number":
            msg = "must be a finite number"
        else:
            msg = f"{err['msg']} (got {err.get('input')!r})"
        out.append((_loc_str(loc), msg))
    return out


class _UniqueKeyLoader(yaml.SafeLoader):
    """A safe loader that refuses duplicate keys (silently keeping the last is a trap)."""


def _construct_mapping(loader, node, deep=False):
    seen = {}
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        if key in seen:
            raise yaml.constructor.ConstructorError(
                None, None, f"duplicate key {key!r} (line {key_node.start_mark.line + 1})",
                key_node.start_mark)
        seen[key] = True
    return yaml.SafeLoader.construct_mapping(loader, node, deep=deep)


_UniqueKeyLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)


def read_yaml(path):
    """The raw mapping of a YAML scenario file (safe loader, duplicate keys refused)."""
    p = Path(path)
    try:
        text = p.read_text()
    except OSError as exc:
        raise ScenarioError(path, [("", f"cannot read file: {exc.strerror or exc}")]) from None
    try:
        data = yaml.load(text, Loader=_UniqueKeyLoader)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None) or getattr(exc, "context_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        what = getattr(exc, "problem", None) or str(exc)
        raise ScenarioError(path, [("", f"not valid YAML{where}: {what}")]) from None
    except ValueError as exc:    # e.g. an impossible date such as 2030-13-01
        raise ScenarioError(path, [("", f"not valid YAML: {exc}")]) from None
    if not isinstance(data, dict):
        raise ScenarioError(path, [("", "a scenario file must be a YAML mapping (key: value)")])
    return data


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


def load(path):
    """Read and validate a scenario file: Scenario, or ScenarioError (all problems)."""
    return validate_mapping(read_yaml(path), path)
