"""Property-based tests: the bundled scenarios mutated (values and types, ranges, keys,
encodings, YAML constructs) and run through `astral validate` (click's CliRunner): each
mutant is either valid (exit 0) or refused with exit 2 and a message naming the file,
never a traceback, never more than a few seconds. Bounded max_examples and derandomized,
so CI stays fast and reproducible."""
import copy
import datetime as dt
import time
from pathlib import Path

import pytest
import yaml
from click.testing import CliRunner
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from astral.cli import main

ROOT = Path(__file__).resolve().parents[1]
BUNDLED = sorted((ROOT / "scenarios").glob("*.yaml"))
RAW = {p.name: yaml.safe_load(p.read_text()) for p in BUNDLED}
TEXT = {p.name: p.read_text() for p in BUNDLED}

FUZZ = settings(max_examples=40, deadline=3000, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
LIMIT_S = 3.0

values = st.one_of(
    st.none(), st.booleans(), st.integers(-10 ** 7, 10 ** 7), st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=12), st.dates(dt.date(1800, 1, 1), dt.date(2200, 1, 1)),
    st.lists(st.one_of(st.integers(-5, 5), st.floats(-10, 10), st.text(max_size=3)), max_size=4),
    st.dictionaries(st.text(max_size=6), st.integers(-3, 3), max_size=2),
    st.sampled_from(["1e-9", "0.5", ".inf", "yes", "2030-02-30", "..", "arcs[0].angle_deg", "warp"]))


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    return tmp_path_factory.mktemp("fuzz")


def paths(obj, prefix=()):
    """Every key path (tuple) of a nested mapping/list, leaves and inner nodes."""
    out = []
    items = obj.items() if isinstance(obj, dict) else enumerate(obj) if isinstance(obj, list) else ()
    for k, v in items:
        out.append(prefix + (k,))
        out += paths(v, prefix + (k,))
    return out


def get_parent(tree, path):
    node = tree
    for p in path[:-1]:
        node = node[p]
    return node


def check(path, expect=None):
    t0 = time.perf_counter()
    res = CliRunner().invoke(main, ["validate", str(path)])
    elapsed = time.perf_counter() - t0
    assert res.exit_code in (0, 2), (res.exit_code, res.output, res.exception)
    assert res.exception is None or isinstance(res.exception, SystemExit), repr(res.exception)
    assert "Traceback" not in res.output
    if res.exit_code == 2:
        assert res.output.startswith(f"{path}: "), res.output
    assert elapsed < LIMIT_S, elapsed
    if expect is not None:
        assert res.exit_code == expect, res.output
    return res


@FUZZ
@given(name=st.sampled_from(sorted(RAW)), data=st.data(), value=values)
def test_changed_value(folder, name, data, value):
    tree = copy.deepcopy(RAW[name])
    where = data.draw(st.sampled_from(paths(tree)))
    get_parent(tree, where)[where[-1]] = value
    p = folder / "value.yaml"
    p.write_text(yaml.safe_dump(tree, allow_unicode=True))
    check(p)


@FUZZ
@given(name=st.sampled_from(sorted(RAW)), data=st.data(), key=st.text(min_size=1, max_size=10),
       drop=st.booleans())
def test_dropped_or_added_key(folder, name, data, key, drop):
    tree = copy.deepcopy(RAW[name])
    where = data.draw(st.sampled_from(paths(tree)))
    parent = get_parent(tree, where)
    if drop:
        del parent[where[-1]]
    elif isinstance(parent, dict):
        parent.setdefault(key, 1)
    p = folder / "key.yaml"
    p.write_text(yaml.safe_dump(tree, allow_unicode=True))
    check(p)


@FUZZ
@given(name=st.sampled_from(sorted(TEXT)),
       codec=st.sampled_from(["utf-8", "utf-8-sig", "utf-16", "utf-16-le", "utf-16-be", "utf-32",
                              "latin-1", "cp1252"]))
def test_encodings(folder, name, codec):
    text = "# caf\u00e9 cr\u00e8me\n" + TEXT[name]
    p = folder / "enc.yaml"
    p.write_bytes(text.encode(codec))
    res = check(p, expect=0 if codec in ("utf-8", "utf-8-sig") else 2)
    if codec.startswith("utf-16") or codec.startswith("utf-32"):
        assert ("the file is UTF-" in res.output) or ("not a text file" in res.output), res.output
    elif res.exit_code:
        assert "not UTF-8 text" in res.output, res.output


SNIPPETS = ["&a ", "*a", "*a ", "!!str ", "!!float ", "!!python/none ", "!!binary ", "<<: ", "<<: *a\n", "? ",
            "- ", "{", "}", "[", "]", ": ", ", ", "\t", "'", '"', "|", ">", "%YAML 1.1\n", "---\n", "...\n",
            "#", "@", "`", "\x00", "\ufeff", "\x85", "\\", "\n", "  ", "~", "1e-9", ".nan", "2030-02-30",
            "&a [*a]", "? [a, b]\n: 1\n", "{a: 1}: 2\n"]


@FUZZ
@given(name=st.sampled_from(sorted(TEXT)), data=st.data(),
       edits=st.lists(st.tuples(st.floats(0, 1), st.sampled_from(SNIPPETS) | st.text(max_size=3)),
                      min_size=1, max_size=4))
def test_yaml_constructs(folder, name, data, edits):
    text = TEXT[name]
    for frac, snippet in edits:
        i = int(frac * len(text))
        text = text[:i] + snippet + text[i:]
    p = folder / "construct.yaml"
    p.write_text(text, encoding="utf-8", errors="surrogatepass")
    check(p)


@FUZZ
@given(name=st.sampled_from(sorted(TEXT)), data=st.data(),
       junk=st.binary(min_size=1, max_size=8))
def test_random_bytes(folder, name, data, junk):
    raw = TEXT[name].encode()
    i = data.draw(st.integers(0, len(raw)))
    p = folder / "bytes.yaml"
    p.write_bytes(raw[:i] + junk + raw[i:])
    check(p)
