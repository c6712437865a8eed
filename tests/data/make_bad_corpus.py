"""Writes tests/data/bad/*.yaml: malformed scenario files, each refused by every command
with exit 2 (tests/test_bad_corpus.py holds what each message must name). Run it from the
repository root to regenerate the corpus: python tests/data/make_bad_corpus.py
The big inputs (10 MB name, alias bomb, deep nesting) are made at test time instead."""
import codecs
import random
from pathlib import Path

OUT = Path(__file__).resolve().parent / "bad"

PLAIN = """name: bad-case
model:
  alpha: 1.4
  epsilon: 0.01
thrust:
  angle_deg: 30
initial:
  elements: {f: 1.0, e: 0.1, omega_deg: 20}
propagate:
  revs: 2
  points: 50
"""

OPT = """name: bad-opt
model: {alpha: 1.4, epsilon: 0.01}
thrust: {angle_deg: 0}
initial: {circular: true}
target: {radius: 1.524, max_days: 2500}
optimize:
  objective: min_time
  vary: [angle_deg]
  bounds: {angle_deg: [-60, 60]}
scan:
  grid: {model.alpha: [0, 1.4, 2]}
"""

DEP = """name: bad-dep
model: {alpha: 1.4, epsilon: 0.03}
thrust:
  arcs:
    - {angle_deg: 0, revs: 0.3}
    - {coast: true, revs: 0.2}
departure: {body: earth, date: 2030-07-01, vinf_kms: 2.0}
target: {body: mars, mode: flyby, max_days: 900}
optimize:
  objective: min_time
  vary: ["arcs[0].angle_deg", "arcs[0].revs", vinf_kms, vinf_angle_deg]
scan:
  departure: {start: 2030-07-01, stop: 2030-08-01, step_days: 10}
"""


def sub(text, old, new):
    assert old in text, old
    return text.replace(old, new, 1)


TEXT = {
    # YAML syntax and constructs
    "empty": "",
    "comment-only": "# nothing here\n",
    "top-list": "- a\n- b\n",
    "top-scalar": "just a line of text\n",
    "unclosed-flow": sub(PLAIN, "{f: 1.0, e: 0.1, omega_deg: 20}", "{f: 1.0, e: 0.1, omega_deg: 20"),
    "bad-indent": sub(PLAIN, "  epsilon: 0.01", "   epsilon: 0.01"),
    "tab-indent": sub(PLAIN, "  epsilon: 0.01", "\tepsilon: 0.01"),
    "duplicate-key": PLAIN + "name: again\n",
    "duplicate-nested-key": sub(PLAIN, "  epsilon: 0.01", "  epsilon: 0.01\n  epsilon: 0.02"),
    "complex-key": PLAIN + "? [a, b]\n: 1\n",
    "mapping-key": PLAIN + "? {a: 1}\n: 1\n",
    "int-key": PLAIN + "1: 2\n",
    "bool-key": sub(PLAIN, "  alpha: 1.4", "  alpha: 1.4\n  on: 1"),
    "null-key": PLAIN + "~: 1\n",
    "alias-key": "base: &k name\n" + PLAIN + "*k : x\n",
    "recursive-alias": PLAIN + "description: &r [a, *r]\n",
    "undefined-alias": PLAIN + "description: *nowhere\n",
    "python-tag": sub(PLAIN, "name: bad-case", "name: !!python/object/apply:os.system ['echo hi']"),
    "unknown-tag": sub(PLAIN, "alpha: 1.4", "alpha: !weird 1.4"),
    "two-documents": PLAIN + "---\n" + PLAIN,
    "merge-scalar": sub(PLAIN, "  alpha: 1.4", "  <<: 5\n  alpha: 1.4"),
    "merge-unknown-key": "description: &d {alpha: 1.4, speed: 3}\n" + sub(
        PLAIN, "model:\n  alpha: 1.4\n  epsilon: 0.01", "model:\n  <<: *d\n  epsilon: 0.01"),
    "control-char": sub(PLAIN, "bad-case", "bad\x07case"),
    # dates
    "date-feb-30": PLAIN.replace("initial:\n  elements: {f: 1.0, e: 0.1, omega_deg: 20}\n", "")
    + "departure: {body: earth, date: 2030-02-30}\n",
    "date-month-13": DEP.replace("date: 2030-07-01", "date: 2030-13-01"),
    "date-number": DEP.replace("date: 2030-07-01", "date: 20300701"),
    "date-with-time": DEP.replace("date: 2030-07-01", "date: 2030-07-01 12:30:00"),
    "date-text": DEP.replace("date: 2030-07-01", "date: next tuesday"),
    "date-outside-ephemeris": DEP.replace("date: 2030-07-01", "date: 1850-01-01"),
    "scan-start-impossible": sub(DEP, "start: 2030-07-01", "start: 2030-06-31"),
    # strict types
    "epsilon-true": sub(PLAIN, "epsilon: 0.01", "epsilon: true"),
    "epsilon-text": sub(PLAIN, "epsilon: 0.01", "epsilon: '0.01'"),
    "alpha-1e-9-text": sub(PLAIN, "alpha: 1.4", "alpha: 1e-9"),
    "alpha-inf": sub(PLAIN, "alpha: 1.4", "alpha: .inf"),
    "alpha-nan": sub(PLAIN, "alpha: 1.4", "alpha: .nan"),
    "alpha-null": sub(PLAIN, "alpha: 1.4", "alpha:"),
    "alpha-list": sub(PLAIN, "alpha: 1.4", "alpha: [1.4]"),
    "points-float": sub(PLAIN, "points: 50", "points: 50.5"),
    "points-bool": sub(PLAIN, "points: 50", "points: yes"),
    "model-scalar": sub(PLAIN, "model:\n  alpha: 1.4\n  epsilon: 0.01", "model: 1.4"),
    "description-list": PLAIN + "description: [a, b]\n",
    "circular-false": sub(PLAIN, "elements: {f: 1.0, e: 0.1, omega_deg: 20}", "circular: false"),
    "refine-text": OPT.replace("  bounds:", "  refine: maybe\n  bounds:"),
    "multistart-float": OPT.replace("  bounds:", "  multistart: 1.5\n  bounds:"),
    "power-table-inf": sub(PLAIN, "model:\n  alpha: 1.4\n  epsilon: 0.01", "model:\n  alpha: 1.4")
    + "spacecraft:\n  mass_kg: 1000\n  thrust_n: 0.3\n  isp_s: 3000\n  power:\n    table:\n"
      "      r_au: [0.8, 1.0, 2.0]\n      factor: [1.4, .inf, 0.4]\n",
    # names
    "name-dotdot": sub(PLAIN, "name: bad-case", "name: .."),
    "name-dot": sub(PLAIN, "name: bad-case", "name: '.'"),
    "name-hidden": sub(PLAIN, "name: bad-case", "name: .hidden"),
    "name-slash": sub(PLAIN, "name: bad-case", "name: ../escape"),
    "name-empty": sub(PLAIN, "name: bad-case", "name: ''"),
    "name-number": sub(PLAIN, "name: bad-case", "name: 12"),
    "name-long": sub(PLAIN, "name: bad-case", "name: " + "n" * 5000),
    "name-missing": sub(PLAIN, "name: bad-case\n", ""),
    # keys and ranges
    "unknown-top-key": PLAIN + "colour: blue\n",
    "unknown-model-key": sub(PLAIN, "  epsilon: 0.01", "  epsilon: 0.01\n  speed: 3"),
    "model-missing": sub(PLAIN, "model:\n  alpha: 1.4\n  epsilon: 0.01\n", ""),
    "epsilon-and-accel": sub(PLAIN, "  epsilon: 0.01", "  epsilon: 0.01\n  accel_mm_s2: 0.06"),
    "arcs-empty": sub(PLAIN, "angle_deg: 30", "arcs: []"),
    "components-zero": sub(PLAIN, "angle_deg: 30", "components: {eta: 0, zeta: 0, xi: 0}"),
    "angle-200": sub(PLAIN, "angle_deg: 30", "angle_deg: 200"),
    "eccentricity-1": sub(PLAIN, "e: 0.1", "e: 1.0"),
    "objective-unknown": OPT.replace("objective: min_time", "objective: fastest"),
    "target-pluto": DEP.replace("body: mars", "body: pluto"),
    "vinf-40": DEP.replace("vinf_kms: 2.0", "vinf_kms: 40"),
    # optimize buildability
    "bounds-unknown": OPT.replace("bounds: {angle_deg: [-60, 60]}", "bounds: {foo: [0, 1], angle_deg: [-60, 60]}"),
    "bounds-reversed": OPT.replace("[-60, 60]", "[60, -60]"),
    "bounds-three": OPT.replace("[-60, 60]", "[-60, 0, 60]"),
    "bounds-text": OPT.replace("[-60, 60]", "[-60, 'sixty']"),
    "vary-unknown": OPT.replace("vary: [angle_deg]", "vary: [warp_factor]"),
    "vary-no-such-arc": DEP.replace('"arcs[0].revs"', '"arcs[3].angle_deg"'),
    "vary-coast-angle": DEP.replace('"arcs[0].revs"', '"arcs[1].angle_deg"'),
    "vary-vinf-no-departure": OPT.replace("vary: [angle_deg]", "vary: [angle_deg, vinf_kms]"),
    "vary-e-with-departure": DEP.replace("vinf_kms, vinf_angle_deg]", "e]"),
    "zip-vary-unknown": OPT.replace("grid: {model.alpha: [0, 1.4, 2]}",
                                    "zip: {thrust.angle_deg: [0, 30], optimize.vary: [[angle_deg], [warp]]}"),
    # scans
    "grid-repeated": OPT.replace("[0, 1.4, 2]", "[0, 1.4, 1.4, 2]"),
    "grid-repeated-int-float": OPT.replace("[0, 1.4, 2]", "[0, 1.4, 2, 2.0]"),
    "grid-text-value": OPT.replace("[0, 1.4, 2]", "[0, 'x', 2]"),
    "grid-bool-value": OPT.replace("[0, 1.4, 2]", "[0, true, 2]"),
    "grid-out-of-range": OPT.replace("[0, 1.4, 2]", "[0, 1.4, 9]"),
    "grid-unknown-key": OPT.replace("model.alpha", "model.beta"),
    "grid-empty-list": OPT.replace("[0, 1.4, 2]", "[]"),
    "grid-scalar": OPT.replace("[0, 1.4, 2]", "1.4"),
    "zip-unequal": OPT.replace("grid: {model.alpha: [0, 1.4, 2]}",
                               "zip: {model.alpha: [0, 1.4], model.epsilon: [0.01]}"),
    "zip-repeated": OPT.replace("grid: {model.alpha: [0, 1.4, 2]}",
                                "zip: {model.alpha: [0, 1.4, 0], model.epsilon: [0.01, 0.02, 0.01]}"),
    "step-1e-9-text": DEP.replace("step_days: 10", "step_days: 1e-9"),
    "step-1e-6": DEP.replace("step_days: 10", "step_days: 1.0e-6"),
    "step-half-day": DEP.replace("step_days: 10", "step_days: 0.5"),
    "step-zero": DEP.replace("step_days: 10", "step_days: 0"),
    "stop-before-start": DEP.replace("stop: 2030-08-01", "stop: 2030-06-01"),
    "date-scanned-twice": DEP + "  grid: {departure.date: [2030-07-01, 2030-07-02]}\n",
    "chunk-size-zero": OPT + "  chunk_size: 0\n",
    "too-many-cases": DEP.replace("start: 2030-07-01, stop: 2030-08-01, step_days: 10",
                                  "start: 1901-01-01, stop: 2099-01-01, step_days: 1")
    + "  grid: {model.epsilon: [0.01, 0.02, 0.03, 0.04, 0.05, 0.06, 0.07, 0.08, 0.09, 0.1,"
      " 0.11, 0.12, 0.13, 0.14, 0.15]}\n",
    "circular-and-scan-departure": OPT.replace("scan:\n", "scan:\n  departure: {start: 2030-01-01, stop: 2030-02-01,"
                                               " step_days: 10}\n"),
}


def main():
    OUT.mkdir(parents=True, exist_ok=True)
    for old in OUT.glob("*.yaml"):
        old.unlink()
    for name, text in TEXT.items():
        (OUT / f"{name}.yaml").write_text(text, encoding="utf-8")
    latin = sub(PLAIN, "name: bad-case", "name: bad-case\ndescription: café crème")
    (OUT / "latin-1.yaml").write_bytes(latin.encode("latin-1"))
    (OUT / "cp1252.yaml").write_bytes(sub(PLAIN, "name: bad-case", "name: bad-case\ndescription: “quoted”")
                                      .encode("cp1252"))
    (OUT / "utf-16-bom.yaml").write_bytes(PLAIN.encode("utf-16"))
    (OUT / "utf-16-be-bom.yaml").write_bytes(codecs.BOM_UTF16_BE + PLAIN.encode("utf-16-be"))
    (OUT / "utf-32-bom.yaml").write_bytes(PLAIN.encode("utf-32"))
    (OUT / "utf-16-no-bom.yaml").write_bytes(PLAIN.encode("utf-16-le"))
    (OUT / "binary.yaml").write_bytes(bytes(random.Random(12).randrange(256) for _ in range(3000)))
    (OUT / "png-header.yaml").write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(range(256)))
    (OUT / "truncated-utf8.yaml").write_bytes(PLAIN.encode() + "description: é".encode()[:-1])
    print(len(list(OUT.glob("*.yaml"))), "files in", OUT)


if __name__ == "__main__":
    main()
