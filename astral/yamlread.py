"""Reading a YAML file that may be hostile: bounded size, time and memory, and one clear
message (file, key path or line) for every malformed input instead of a traceback.

Rules (docs/scenario.md, "Limits and strictness"):

* the file is at most MAX_FILE_BYTES and UTF-8 (a UTF-8 byte-order mark is allowed; a
  UTF-16/32 file is named as such);
* nesting at most MAX_DEPTH mappings/lists deep, every string at most MAX_STRING chars,
  at most MAX_NODES values in the document *after* expanding aliases;
* keys are plain text (no lists, mappings, numbers, booleans or null as keys), no key twice;
* anchors and aliases are allowed (shared arcs, bounds ...) and so are merge keys
  (``<<: *defaults``); their expansion counts against MAX_NODES, computed on the node graph
  before any Python object is built, so an alias bomb ("billion laughs") is refused in
  milliseconds; an alias inside its own anchor (a recursive document) is refused;
* an impossible date (2030-02-30) is refused with its key path and line.

Only yaml's safe tags are constructed. The work before construction is linear in the
file: one pass over the parser's events (depth, string sizes, node count), the composed
node graph walked once (keys, dates, expanded size).
"""
from __future__ import annotations

import codecs
import datetime as _dt
from pathlib import Path

import yaml

from .errors import ScenarioError

MAX_FILE_BYTES = 1 << 20        # 1 MiB
MAX_DEPTH = 32                  # nested mappings / lists
MAX_STRING = 10_000             # characters of one string (key or value)
MAX_NODES = 100_000             # values in the document, aliases expanded
EXCERPT = 60                    # characters of the offending input quoted in a message

_Base = getattr(yaml, "CSafeLoader", yaml.SafeLoader)   # libyaml when available (fast)
_STR = "tag:yaml.org,2002:str"
_MERGE = "tag:yaml.org,2002:merge"
_TIMESTAMP = "tag:yaml.org,2002:timestamp"


class YamlProblem(Exception):
    """One problem of a YAML file: key path ('' when unknown) and message (with the line)."""

    def __init__(self, key, msg):
        self.key, self.msg = key, msg
        super().__init__(f"{key}: {msg}" if key else msg)


def excerpt(value, n=EXCERPT):
    """repr of a value (a date as the YAML wrote it: 2031-03-01), cut to about n characters (and
    its length said) for messages."""
    if isinstance(value, (str, bytes)) and len(value) > n:
        return f"{value[:n]!r}... ({len(value)} characters)"
    text = value.isoformat() if isinstance(value, (_dt.date, _dt.datetime)) else repr(value)
    return text if len(text) <= n else text[:n] + "..."


def _line(mark):
    return f"line {mark.line + 1}, column {mark.column + 1}" if mark is not None else "an unknown line"


def _key_text(path):
    out = ""
    for part in path:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out


def decode(raw: bytes) -> str:
    """Bytes of a scenario file -> text; UTF-8 only (YamlProblem otherwise)."""
    for bom, name in ((codecs.BOM_UTF32_LE, "UTF-32"), (codecs.BOM_UTF32_BE, "UTF-32"),
                      (codecs.BOM_UTF16_LE, "UTF-16"), (codecs.BOM_UTF16_BE, "UTF-16")):
        if raw.startswith(bom):     # UTF-32 LE first: its mark starts with UTF-16 LE's
            raise YamlProblem("", f"the file is {name} (it starts with a {name} byte-order mark); "
                                  "scenario files are UTF-8: save it as UTF-8")
    if raw.startswith(codecs.BOM_UTF8):
        raw = raw[len(codecs.BOM_UTF8):]
    if b"\x00" in raw[:4096]:
        raise YamlProblem("", "not a text file (it holds NUL bytes); scenario files are UTF-8 YAML text")
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw.count(b"\n", 0, exc.start) + 1
        col = exc.start - (raw.rfind(b"\n", 0, exc.start) + 1) + 1
        raise YamlProblem("", f"not UTF-8 text: byte 0x{raw[exc.start]:02x} at line {line}, column {col} "
                              "(Latin-1 or another encoding?); scenario files are UTF-8: save it as "
                              "UTF-8") from None


def read_text(path) -> str:
    """The UTF-8 text of a file of at most MAX_FILE_BYTES (OSError / YamlProblem)."""
    p = Path(path)
    with open(p, "rb") as fh:
        raw = fh.read(MAX_FILE_BYTES + 1)
    if len(raw) > MAX_FILE_BYTES:
        size = p.stat().st_size
        what = f"{size / 2 ** 20:.1f} MiB" if size > MAX_FILE_BYTES else f"more than {MAX_FILE_BYTES // 2 ** 20} MiB"
        raise YamlProblem("", f"the file is {what}; a scenario file is at most "
                              f"{MAX_FILE_BYTES // 2 ** 20} MiB")
    return decode(raw)


# ------------------------------------------------------------------ events: depth, sizes

def _scan_events(text, loader_cls):
    """One pass over the parser's events: nesting depth, string sizes, complex keys and the
    number of values (before alias expansion), each refused with its key path and line."""
    stack = []          # frames [kind, key-or-index, expecting_key]
    path = []
    count = 0
    for ev in yaml.parse(text, Loader=loader_cls):
        if isinstance(ev, (yaml.MappingEndEvent, yaml.SequenceEndEvent)):
            stack.pop()
            if stack:           # a nested collection ends: back to its parent's path
                path.pop()
            _after_value(stack, path)
            continue
        if not isinstance(ev, (yaml.ScalarEvent, yaml.AliasEvent, yaml.MappingStartEvent,
                               yaml.SequenceStartEvent)):
            continue
        count += 1
        if count > MAX_NODES:
            raise YamlProblem("", f"more than {MAX_NODES} values in the file (at {_line(ev.start_mark)})")
        top = stack[-1] if stack else None
        is_key = top is not None and top[0] == "map" and top[2]
        if is_key:
            if not isinstance(ev, yaml.ScalarEvent):
                what = "an alias" if isinstance(ev, yaml.AliasEvent) else "a mapping or a list"
                raise YamlProblem(_key_text(path), f"{what} used as a key at {_line(ev.start_mark)}; "
                                                   "keys are plain text")
            if len(ev.value) > MAX_STRING:
                raise YamlProblem(_key_text(path), f"a key of {len(ev.value)} characters at "
                                                   f"{_line(ev.start_mark)} (at most {MAX_STRING})")
            top[1], top[2] = ev.value[:EXCERPT], False
            continue
        here = path + ([top[1]] if top is not None else [])
        if isinstance(ev, yaml.ScalarEvent):
            if len(ev.value) > MAX_STRING:
                raise YamlProblem(_key_text(here), f"a string of {len(ev.value)} characters at "
                                                   f"{_line(ev.start_mark)} (at most {MAX_STRING}): "
                                                   f"{excerpt(ev.value)}")
            _after_value(stack, path)
        elif isinstance(ev, yaml.AliasEvent):
            _after_value(stack, path)
        else:
            if len(stack) >= MAX_DEPTH:
                raise YamlProblem(_key_text(here), f"nested more than {MAX_DEPTH} levels deep at "
                                                   f"{_line(ev.start_mark)}")
            if top is not None:
                path.append(top[1])
            stack.append(["map", None, True] if isinstance(ev, yaml.MappingStartEvent) else ["seq", 0, False])


def _after_value(stack, path):
    """A value of the top collection is complete: next key, or next list index."""
    if not stack:
        return
    top = stack[-1]
    if top[0] == "map":
        top[2] = True
    else:
        top[1] += 1


# ------------------------------------------------------------------ nodes: keys, dates, aliases

def _check_graph(root, constructor):
    """Walk the composed node graph once (iteratively): keys are text, dates exist, no
    recursive alias, at most MAX_NODES values once aliases are expanded."""
    size = {}                   # id(node) -> expanded size (done)
    active = set()              # ids on the current path (a cycle = a recursive alias)
    stack = [(root, (), False)]
    while stack:
        node, path, done = stack.pop()
        nid = id(node)
        if done:
            active.discard(nid)
            kids = _children(node)
            size[nid] = 1 + sum(size[id(k)] for _p, k in kids)
            if size[nid] > MAX_NODES:
                raise YamlProblem(_key_text(path), f"more than {MAX_NODES} values once the aliases "
                                                   f"(*name) are expanded (alias bomb?); refused")
            continue
        if nid in size:
            continue
        if nid in active:
            raise YamlProblem(_key_text(path), f"an alias refers to its own anchor at "
                                               f"{_line(node.start_mark)} (a recursive document)")
        if isinstance(node, yaml.ScalarNode):
            if node.tag == _TIMESTAMP:
                try:
                    constructor.construct_yaml_timestamp(node)
                except ValueError as exc:
                    raise YamlProblem(_key_text(path), f"{excerpt(node.value)} at {_line(node.start_mark)} "
                                                       f"is not a valid date ({exc})") from None
            size[nid] = 1
            continue
        if isinstance(node, yaml.MappingNode):
            for k, _v in node.value:
                if k.tag == _MERGE:
                    continue
                if not isinstance(k, yaml.ScalarNode) or k.tag != _STR:
                    shown = excerpt(k.value) if isinstance(k, yaml.ScalarNode) else "a collection"
                    raise YamlProblem(_key_text(path), f"the key {shown} at {_line(k.start_mark)} is not "
                                                       "text; keys are plain text (quote it: \"...\")")
        active.add(nid)
        stack.append((node, path, True))
        for p, k in reversed(_children(node)):
            stack.append((k, path + (p,), False))


def _children(node):
    if isinstance(node, yaml.SequenceNode):
        return [(i, k) for i, k in enumerate(node.value)]
    if isinstance(node, yaml.MappingNode):
        out = []
        for k, v in node.value:
            name = "<<" if k.tag == _MERGE else (k.value[:EXCERPT] if isinstance(k, yaml.ScalarNode) else "?")
            out.append((name, k))
            out.append((name, v))
        return out
    return []


# ------------------------------------------------------------------ the loader

class _Loader(_Base):
    """Safe loader: duplicate keys refused, merge keys supported."""


def _construct_mapping(loader, node, deep=False):
    seen = {}
    for key_node, _ in node.value:
        if key_node.tag == _MERGE:
            continue
        key = key_node.value
        if key in seen:
            raise yaml.constructor.ConstructorError(
                None, None, f"duplicate key {excerpt(key)} (line {key_node.start_mark.line + 1}; first at "
                            f"line {seen[key] + 1})", key_node.start_mark)
        seen[key] = key_node.start_mark.line
    return yaml.SafeLoader.construct_mapping(loader, node, deep=deep)


_Loader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)


def load_text(text):
    """YAML text -> Python data under the rules above (YamlProblem, or yaml.YAMLError)."""
    _scan_events(text, _Loader)
    loader = _Loader(text)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        _check_graph(node, loader)
        return loader.construct_document(node)
    finally:
        loader.dispose()


def yaml_error_text(exc):
    """A yaml.YAMLError -> one line: what is wrong and where."""
    mark = getattr(exc, "problem_mark", None) or getattr(exc, "context_mark", None)
    where = f" at {_line(mark)}" if mark else ""
    what = getattr(exc, "problem", None) or str(exc).splitlines()[0]
    ctx = getattr(exc, "context", None)
    if ctx and "constructor" in ctx:
        ctx = None
    text = f"{ctx}: {what}" if ctx else str(what)
    if "nesting depth" in text:
        text += f" (a scenario file is nested at most {MAX_DEPTH} levels)"
    return f"not valid YAML{where}: {text[:200]}"


def read_yaml(path):
    """The raw mapping of a YAML scenario file, read under the limits of
    astral.yamlread (UTF-8, size, depth, strings, aliases, keys, dates): anything
    else is a ScenarioError naming the file and the key path or line."""
    try:
        text = read_text(path)
        data = load_text(text)
    except OSError as exc:
        raise ScenarioError(path, [("", f"cannot read file: {exc.strerror or exc}")]) from None
    except YamlProblem as exc:
        raise ScenarioError(path, [(exc.key, exc.msg)]) from None
    except yaml.YAMLError as exc:
        raise ScenarioError(path, [("", yaml_error_text(exc))]) from None
    except (ValueError, TypeError, RecursionError, MemoryError) as exc:   # last resort, no traceback
        raise ScenarioError(path, [("", f"not valid YAML: {type(exc).__name__}: "
                                        f"{excerpt(str(exc), 200)}")]) from None
    if not isinstance(data, dict):
        raise ScenarioError(path, [("", "a scenario file must be a YAML mapping (key: value)")])
    return data
