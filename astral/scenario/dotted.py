"""Dotted keys into scenario mappings (copy on write) and the canonical form of a mapping: the
two operations the scan expansion (expand) and the load-time checks (checks) share."""
from __future__ import annotations

import datetime as _dt
from collections.abc import Mapping
from typing import Any

from ..tables import iso as _iso
from .schema import exclusive_paths

EXCLUSIVE = exclusive_paths()
#: dotted key -> the names in its own mapping that setting it removes (from EXCLUSIVE)
_SIBLINGS = {k: tuple(o.rsplit(".", 1)[1] for o in v if o.rsplit(".", 1)[0] == k.rsplit(".", 1)[0])
             for k, v in EXCLUSIVE.items()}


def _canon(obj: Any) -> Any:
    """JSON-ready canonical form: dates -> ISO, numbers -> float, tuples -> lists."""
    if isinstance(obj, Mapping):
        return {str(k): _canon(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_canon(v) for v in obj]
    if isinstance(obj, bool) or obj is None or isinstance(obj, str):
        return obj
    if isinstance(obj, (_dt.date, _dt.datetime)):
        return _iso(obj)
    if hasattr(obj, "item") and callable(obj.item):   # numpy scalar
        return _canon(obj.item())
    if isinstance(obj, (int, float)):
        return float(obj)
    return str(obj)


def _set_dotted(tree: dict, dotted: str, value: Any) -> None:
    """Set ``tree[a][b]... = value`` for ``dotted = 'a.b...'`` (creates mappings). The
    containers on the path are copied before they are changed (the rest of ``tree`` is shared,
    never mutated), so ``_set_dotted(dict(base), ...)`` leaves ``base`` as it was."""
    parts = dotted.split(".")
    if not all(parts):
        raise ValueError(f"scan: bad key {dotted!r}")
    node: Any = tree
    for i, p in enumerate(parts[:-1]):
        if isinstance(node, list):
            key: Any = int(p)
            nxt = node[key]
        else:
            key, nxt = p, node.get(p)
            if nxt is None:
                nxt = {}
        if not isinstance(nxt, (dict, list)):
            raise ValueError(f"scan: cannot set {dotted!r}: {'.'.join(parts[:i + 1])} is not a mapping")
        nxt = dict(nxt) if isinstance(nxt, dict) else list(nxt)     # copy on write
        node[key] = nxt
        node = nxt
    last = parts[-1]
    if isinstance(node, list):
        node[int(last)] = value
        return
    node[last] = value
    for other in _SIBLINGS.get(dotted, ()):
        node.pop(other, None)
