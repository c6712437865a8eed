"""The corpus of malformed scenario files (tests/data/bad, made by tests/data/make_bad_corpus.py)
and the big ones made here: every command that reads a scenario (validate, optimize, scan,
plot) refuses each with exit 2, the same message naming the file and the key path or line,
no traceback, in bounded time; the alias bomb also in bounded memory (a subprocess under
RLIMIT_AS)."""
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

import pytest
from click.testing import CliRunner

from astral.cli import main

ROOT = Path(__file__).resolve().parents[1]
BAD = ROOT / "tests" / "data" / "bad"

# file -> what the message must name: the key path, or the line (file-level problems: the rule)
EXPECT = {
    "alias-key": "line 13", "alpha-1e-9-text": "model.alpha: expected a number, got the text '1e-9'; quoted",
    "alpha-inf": "model.alpha: must be a finite number", "alpha-list": "model.alpha: expected a number",
    "alpha-nan": "model.alpha: must be a finite", "alpha-null": "model.alpha: expected a number",
    "angle-200": "thrust.angle_deg: 200", "arcs-empty": "thrust.arcs:", "bad-indent": "line 4",
    "binary": "not UTF-8 text", "bool-key": "model: the key 'on' at line 4", "bounds-reversed": "optimize.bounds",
    "bounds-text": "optimize.bounds.angle_deg[1]: expected a number", "bounds-three": "optimize.bounds.angle_deg",
    "bounds-unknown": "optimize.bounds.foo: 'foo' is not a decision variable; allowed: angle_deg",
    "chunk-size-zero": "scan.chunk_size", "circular-and-scan-departure": "initial: give either initial",
    "circular-false": "initial.circular", "comment-only": "must be a YAML mapping", "complex-key": "line 12",
    "components-zero": "thrust.components", "control-char": "control characters are not allowed",
    "cp1252": "not UTF-8 text: byte 0x93 at line 2", "date-feb-30": "departure.date: '2030-02-30' at line 10",
    "date-month-13": "departure.date: '2030-13-01' at line 7", "date-number": "departure.date: expected a date",
    "date-outside-ephemeris": "departure.date: 1850-01-01 is outside", "date-scanned-twice": "scan: departure.date",
    "date-text": "departure.date: 'next tuesday'", "date-with-time": "departure.date: 2030-07-01T12:30:00 has a time",
    "description-list": "description: expected text", "duplicate-key": "line 12", "duplicate-nested-key": "line 5",
    "eccentricity-1": "initial.elements.e", "empty": "must be a YAML mapping",
    "epsilon-and-accel": "model: give only one of", "epsilon-text": "model.epsilon: expected a number, got the text",
    "epsilon-true": "model.epsilon: expected a number, got true", "grid-bool-value": "model.alpha: expected a number",
    "grid-empty-list": "scan.grid.model.alpha", "grid-out-of-range": "model.alpha: 9 is out of range",
    "grid-repeated-int-float": "scan.grid.model.alpha: the value 2.0 is repeated",
    "grid-repeated": "scan.grid.model.alpha: the value 1.4 is repeated", "grid-scalar": "scan.grid.model.alpha",
    "grid-text-value": "model.alpha: expected a number, got the text 'x' (in the case model.alpha='x')",
    "grid-unknown-key": "scan.grid.model.beta", "int-key": "the key '1' at line 12",
    "latin-1": "not UTF-8 text: byte 0xe9 at line 2, column 17", "mapping-key": "line 12",
    "merge-scalar": "line 3", "merge-unknown-key": "model.speed: unknown key", "model-missing": "model: required",
    "model-scalar": "model: expected a mapping", "multistart-float": "optimize.multistart: expected a whole number",
    "name-dot": "name: '.' is not allowed", "name-dotdot": "name: '..' is not allowed",
    "name-empty": "name:", "name-hidden": "name: '.hidden'", "name-long": "(5000 characters)",
    "name-missing": "name: required", "name-number": "name: expected text", "name-slash": "name: '../escape'",
    "null-key": "line 12", "objective-unknown": "optimize.objective", "png-header": "not a text file",
    "points-bool": "propagate.points: expected a whole number", "points-float": "propagate.points",
    "power-table-inf": "spacecraft.power.table.factor[1]: must be a finite", "python-tag": "line 1",
    "recursive-alias": "description[1]: an alias refers to its own anchor at line 12", "refine-text": "optimize.refine",
    "scan-start-impossible": "scan.departure.start: '2030-06-31' at line 13",
    "step-1e-6": "scan.departure.step_days", "step-1e-9-text": "scan.departure.step_days: expected a number, got the text",
    "step-half-day": "scan.departure.step_days", "step-zero": "scan.departure.step_days",
    "stop-before-start": "scan.departure: stop", "tab-indent": "line 4", "target-pluto": "target.body",
    "too-many-cases": "scan: 1084800 cases (72320 dates x 15 grid points x 1 zip tuples) is more than the limit "
                      "of 1000000; give --max-cases 1084800",
    "top-list": "must be a YAML mapping", "top-scalar": "must be a YAML mapping",
    "truncated-utf8": "not UTF-8 text: byte 0xc3 at line 12", "two-documents": "line 12",
    "unclosed-flow": "line 9", "undefined-alias": "line 12", "unknown-model-key": "model.speed: unknown key",
    "unknown-tag": "line 3", "unknown-top-key": "colour: unknown key",
    "utf-16-be-bom": "the file is UTF-16", "utf-16-bom": "the file is UTF-16 (it starts with a UTF-16 byte-order mark)",
    "utf-16-no-bom": "not a text file", "utf-32-bom": "the file is UTF-32",
    "vary-coast-angle": "optimize.vary: 'arcs[1].angle_deg': no such thrust arc",
    "vary-e-with-departure": "optimize.vary: 'e'", "vary-no-such-arc": "optimize.vary: 'arcs[3].angle_deg'",
    "vary-unknown": "optimize.vary: 'warp_factor' is not a decision variable; allowed:",
    "vary-vinf-no-departure": "optimize.vary: 'vinf_kms' needs a departure",
    "vinf-40": "departure.vinf_kms", "zip-repeated": "scan.zip: the tuples [0] and [2]",
    "zip-unequal": "scan:", "zip-vary-unknown": "optimize.vary: 'warp'",
}
FILES = sorted(BAD.glob("*.yaml"))


def commands(path, tmp_path):
    return {"validate": ["validate", str(path)], "optimize": ["optimize", str(path)],
            "scan": ["scan", str(path), "-o", str(tmp_path / "out"), "-q"],
            "plot": ["plot", str(path), "-o", str(tmp_path / "p.png")]}


def refused(args, limit_s=5.0):
    t0 = time.perf_counter()
    res = CliRunner().invoke(main, args)
    dt = time.perf_counter() - t0
    assert res.exit_code == 2, (args, res.exit_code, res.output, res.exception)
    assert "Traceback" not in res.output
    assert dt < limit_s, (args, dt)
    return res.output


def test_corpus_is_complete():
    assert len(FILES) >= 60
    assert {p.stem for p in FILES} == set(EXPECT)


@pytest.mark.parametrize("path", FILES, ids=[p.stem for p in FILES])
def test_every_command_refuses_with_the_same_message(path, tmp_path):
    outs = {name: refused(args) for name, args in commands(path, tmp_path).items()}
    msg = outs["validate"]
    assert msg.startswith(f"{path}: "), msg
    assert EXPECT[path.stem] in msg, msg
    assert all(len(line) < 400 for line in msg.splitlines()), msg     # short excerpts only
    for name, out in outs.items():
        assert out == msg, (name, out, msg)
    assert not (tmp_path / "out").exists() and not (tmp_path / "p.png").exists()


# ------------------------------------------------------------------ big inputs, made here

HEAD = "model: {alpha: 1.4, epsilon: 0.01}\nthrust: {angle_deg: 0}\npropagate: {revs: 1}\n"


def bomb(levels=9):
    text = 'l0: &l0 ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]\n'
    for i in range(1, levels):
        text += f"l{i}: &l{i} [" + ", ".join([f"*l{i - 1}"] * 9) + "]\n"
    return "description:\n  " + text.replace("\n", "\n  ").rstrip() + f"\nname: *l{levels - 1}\n" + HEAD


BIG = {
    "name-10MB": ("name: " + "a" * (10 * 2 ** 20) + "\n" + HEAD, "the file is 10.0 MiB; a scenario file is at most 1 MiB"),
    "name-100k": ("name: " + "a" * 100_000 + "\n" + HEAD, "name: a string of 100000 characters at line 1"),
    "alias-bomb": (bomb(), "once the aliases (*name) are expanded"),
    "deep-block": ("name: x\n" + HEAD + "description:\n" + "".join("  " * i + "- \n" for i in range(60)),
                   "description[0][0]"),
    "deep-flow": ("name: x\n" + HEAD + "description: " + "[" * 100_000 + "]" * 100_000 + "\n", "line 5"),
    "deep-mapping": ("name: x\n" + HEAD + "description:\n" + "".join("  " * (i + 1) + f"k{i}:\n" for i in range(40)),
                     "description.k0.k1"),
    "many-values": ("name: x\n" + HEAD + "description: [" + ", ".join(["1"] * 300_000) + "]\n",
                    "more than 100000 values"),
}


@pytest.mark.parametrize("name", sorted(BIG))
def test_big_inputs_refused_quickly(name, tmp_path):
    text, fragment = BIG[name]
    path = tmp_path / f"{name}.yaml"
    path.write_text(text)
    out = refused(["validate", str(path)])
    assert out.startswith(f"{path}: ") and fragment in out, out[:500]
    assert len(out) < 1000, len(out)


def test_alias_bomb_bounded_memory(tmp_path):
    """In a subprocess limited to 1 GiB of address space, and 5 s."""
    path = tmp_path / "bomb.yaml"
    path.write_text(bomb(12))

    def limit():
        resource.setrlimit(resource.RLIMIT_AS, (1 << 30, 1 << 30))

    env = dict(os.environ, PYTHONPATH=str(ROOT), OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1",
               MKL_NUM_THREADS="1")
    t0 = time.perf_counter()
    res = subprocess.run([sys.executable, "-m", "astral.cli", "validate", str(path)], capture_output=True,
                         text=True, preexec_fn=limit, env=env, timeout=60)
    dt = time.perf_counter() - t0
    assert res.returncode == 2, res.stderr[-2000:]
    assert "Traceback" not in res.stderr and "MemoryError" not in res.stderr
    assert "once the aliases (*name) are expanded" in res.stderr
    assert dt < 10, dt     # interpreter start-up and imports included


def test_merge_keys_and_anchors_work(tmp_path):
    path = tmp_path / "merge.yaml"
    path.write_text("name: merged\nmodel: {alpha: 1.4, epsilon: 0.01}\npropagate: {revs: 3}\nthrust:\n"
                    "  arcs:\n    - &a {angle_deg: 10, revs: 1}\n    - {<<: *a, angle_deg: 20}\n"
                    "    - <<: *a\n      revs: 1.5\n")
    res = CliRunner().invoke(main, ["validate", str(path)])
    assert res.exit_code == 0, res.output
    from astral.scenario import load
    arcs = load(path).raw["thrust"]["arcs"]
    assert arcs == [{"angle_deg": 10, "revs": 1}, {"angle_deg": 20, "revs": 1}, {"angle_deg": 10, "revs": 1.5}]


def test_utf8_bom_is_accepted(tmp_path):
    path = tmp_path / "bom.yaml"
    path.write_bytes(b"\xef\xbb\xbf" + ("name: bom\n" + HEAD).encode())
    res = CliRunner().invoke(main, ["validate", str(path)])
    assert res.exit_code == 0, res.output
