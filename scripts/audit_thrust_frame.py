"""Random 3-D planet flybys solved in both thrust frames (thrust.frame ecliptic and orbit), refine off:
how often the analytic optimum is valid, and its exact 3-D miss over the method's expected error.

Cases: tests/test_threed.py's Mars and Venus flybys (a thrust arc then a coast, the launch speed free
up to 2 / 1.5 km/s), target.planar false, departures drawn from 2030-01-01 + [0, 900) days, eps drawn
from [0.015, 0.04]. One JSON line per case on standard output; a summary at the end.

    python scripts/audit_thrust_frame.py [SEED] [N]

Measured on 2026-12-24 (seeds 1 and 2, 12 cases each): 17 optimal in both frames, 7 infeasible in both;
valid 15 of 17 in the orbit frame against 10 of 17; miss / expected error median 0.11, max 0.41 against
0.42, 3.55 (docs/scenario.md, "Planet targets in 3-D").
"""
import copy
import datetime as dt
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from test_threed import MARS, VENUS  # noqa: E402

from astral import optimize as O  # noqa: E402


def case(rng):
    body = "mars" if rng.random() < 0.5 else "venus"
    d = copy.deepcopy(MARS if body == "mars" else VENUS)
    d["departure"]["date"] = (dt.date(2030, 1, 1) + dt.timedelta(days=int(rng.integers(0, 900)))).isoformat()
    d["model"]["epsilon"] = float(rng.uniform(0.015, 0.04))
    d["target"]["planar"] = False
    d["optimize"]["refine"] = False
    return d


def main(seed=1, n=12):
    rng = np.random.default_rng(seed)
    recs = []
    for _ in range(n):
        base = case(rng)
        rec = {"body": base["target"]["body"], "date": base["departure"]["date"], "eps": base["model"]["epsilon"]}
        for frame in ("ecliptic", "orbit"):
            d = copy.deepcopy(base)
            d["thrust"]["frame"] = frame
            t = time.perf_counter()
            r = O.solve_case(d)
            rec[frame] = dict(status=r["status"], valid=bool(r.get("valid", False)), t_days=r.get("t_days"),
                              miss_numeric=r.get("miss_numeric"), expected_error=r.get("expected_error"),
                              seconds=time.perf_counter() - t)
        print(json.dumps(rec), flush=True)
        recs.append(rec)
    both = [r for r in recs if r["ecliptic"]["status"] == r["orbit"]["status"] == "optimal"]
    for frame in ("ecliptic", "orbit"):
        q = np.array([r[frame]["miss_numeric"] / r[frame]["expected_error"] for r in both]) if both else np.zeros(0)
        print(f"{frame}: optimal in both frames {len(both)} of {len(recs)}, valid {sum(r[frame]['valid'] for r in both)}, "
              f"miss/expected median {np.median(q) if len(q) else float('nan'):.2f} max {q.max() if len(q) else float('nan'):.2f}")


if __name__ == "__main__":
    main(*(int(a) for a in sys.argv[1:3]))
