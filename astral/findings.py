"""What a results table found, in a few lines: counts by status, how many optimal rows are
outside the analytic domain (``valid`` False) and why (``validity``), the best valid row.

    f = summarize(pandas.read_csv("results/big-study.csv"))
    print("\\n".join(summary_lines(f)))

Pure: takes a DataFrame (a scan or optimize table, columns of shared/spec/contract.md plus
``valid``/``validity``/``valid_refined`` where present) and returns values; the CLI prints.
"""
import dataclasses
import math
import re
from collections import Counter

import pandas as pd

#: substrings of ``validity`` -> short reason (astral.analytic.validity and optimize._validity texts)
REASONS = (
    ("local thrust/gravity ratio", "local thrust/gravity ratio eps*r^(2-alpha) above the method's limit"),
    ("time of flight: eps", "flight time only first-order accurate (eps*r^(2-alpha) above 0.02)"),
    ("eccentricity too large", "eccentricity too large for the method (e^2 > eps)"),
    ("miss_numeric", "numeric miss above the method's expected error"),
    ("analytic escape", "analytic escape (f -> 0) before the end"),
    ("out of the ecliptic", "out-of-plane thrust outside the method's domain"),
    ("domain check failed", "the domain check could not be run"),
)


@dataclasses.dataclass(frozen=True)
class Findings:
    """Summary of a results table (see summarize)."""
    rows: int
    counts: dict                 # status -> rows, most frequent first
    optimal: int                 # rows with status optimal
    invalid: int                 # optimal rows with valid False
    reasons: tuple               # ((short reason, optimal invalid rows with it), ...), most frequent first
    best: dict | None            # best valid optimal row (lowest objective): column -> value
    best_refined: dict | None    # best optimal row with valid_refined True, when no row is valid
    objective_name: str | None
    scanned: tuple               # the table's scanned columns (before `case`)
    on_bounds: tuple = ()        # ((variable (lower|upper), optimal rows on that bound), ...), most first


def _true(s):
    return s.astype(str).str.lower().isin(["true", "1", "1.0"])


def validity_reasons(text):
    """The short reasons (REASONS) named in one ``validity`` text -> list; a text that matches
    none gives its first clause without numbers in parentheses; 'ok' gives []."""
    text = "" if text is None or (isinstance(text, float) and math.isnan(text)) else str(text)
    if text.startswith("analytic: "):
        text = text[len("analytic: "):].split(" ; refined:")[0]
    if text.strip() in ("", "ok"):
        return []
    found = [short for key, short in REASONS if key in text]
    if not found:
        first = re.sub(r"\s*\([^)]*\d[^)]*\)", "", text.split(";")[0]).strip()
        found = [first or text.strip()]
    return found


def _scanned(df):
    cols = list(df.columns)
    return tuple(c for c in cols[:cols.index("case")]) if "case" in cols else ()


def summarize(df):
    """Findings of a scan/optimize results table (pandas DataFrame) -> Findings."""
    status = df["status"].fillna("").astype(str) if "status" in df else pd.Series([""] * len(df))
    counts = dict(sorted(Counter(status).items(), key=lambda kv: (-kv[1], kv[0])))
    ok = status == "optimal"
    valid = _true(df["valid"]) if "valid" in df else pd.Series(True, index=df.index)
    inval = ok & ~valid
    reasons = Counter()
    if "validity" in df:
        for text in df.loc[inval, "validity"]:
            reasons.update(set(validity_reasons(text)))
    obj = pd.to_numeric(df["objective"], errors="coerce") if "objective" in df else pd.Series(float("nan"),
                                                                                              index=df.index)
    name = (str(df["objective_name"].dropna().iloc[0]) if "objective_name" in df
            and df["objective_name"].notna().any() else None)
    # min_* objectives: lowest is best; max_radius: highest
    sign = -1.0 if name == "max_radius" else 1.0

    def best_of(mask, col):
        vals = pd.to_numeric(df[col], errors="coerce") if col in df else obj
        vals = vals.where(mask)
        if not vals.notna().any():
            return None
        return {k: v for k, v in df.loc[(sign * vals).idxmin()].items()}

    best = best_of(ok & valid, "objective")
    best_ref = None
    if best is None and "valid_refined" in df:
        col = "objective_refined" if "objective_refined" in df else "objective"
        best_ref = best_of(ok & _true(df["valid_refined"]), col)
    bounds = Counter()
    if "on_bounds" in df:
        for text in df.loc[ok, "on_bounds"].dropna().astype(str):
            bounds.update({b.strip() for b in text.split(";") if b.strip()})
    return Findings(len(df), counts, int(ok.sum()), int(inval.sum()),
                    tuple(sorted(reasons.items(), key=lambda kv: (-kv[1], kv[0]))), best, best_ref, name,
                    _scanned(df), tuple(sorted(bounds.items(), key=lambda kv: (-kv[1], kv[0]))))


def _objective_text(row, name, refined=False):
    from .plotstyle import OBJECTIVES, eps_unit, table_r0
    col = "objective_refined" if refined and "objective_refined" in row else "objective"
    v = row.get(col)
    try:
        v = float(v)
    except (TypeError, ValueError):
        return f"objective {v}"
    q, u = OBJECTIVES.get(name or "", (f"objective ({name})" if name else "objective", ""))
    if name == "min_epsilon":                  # at the row's own r0 (optimize rows carry r0_au)
        f, q, u = eps_unit(table_r0(pd.DataFrame([row])))
        v *= f
    return f"{q} {v:.4g} {u}".strip()


def _where(row, scanned, refined=False):
    parts = []
    for c in scanned:
        v = row.get(f"{c}_refined", row.get(c)) if refined and c == "arrival" else row.get(c)
        if c == "case" or v is None or (isinstance(v, float) and math.isnan(v)):
            continue
        parts.append(f"{c} = {v:g}" if isinstance(v, float) else f"{c} = {v}")
    return ", ".join(parts)


def summary_lines(f):
    """The closing lines of a scan (list of str): statuses, the rows outside the analytic
    domain and the most common reason, the optimal rows on a bound (on_bounds), the best valid row. The line about invalid rows
    starts with 'outside the analytic domain' (the CLI prints it as a warning)."""
    lines = ["statuses: " + (", ".join(f"{n} {s or '(none)'}" for s, n in f.counts.items()) or "no rows")]
    if f.invalid:
        line = (f"outside the analytic domain: {f.invalid} of {f.optimal} optimal rows (valid = False)")
        if f.reasons:
            why, n = f.reasons[0]
            line += f"; most common reason ({n} of {f.invalid}): {why}"
        lines.append(line)
    elif f.optimal:
        lines.append(f"outside the analytic domain: none of the {f.optimal} optimal rows")
    if f.on_bounds:
        lines.append("optimal rows on a bound of their box (on_bounds; wider optimize.bounds may do better, "
                     "but not on the analytic domain's): "
                     + ", ".join(f"{b} {n}" for b, n in f.on_bounds) + f" of {f.optimal}")
    if f.best is not None:
        where = _where(f.best, f.scanned)
        lines.append(f"best valid row: {_objective_text(f.best, f.objective_name)}"
                     + (f" at {where}" if where else "") + f" (case {f.best.get('case')})")
    elif f.optimal:
        line = "best valid row: none (no optimal row is inside the analytic domain)"
        if f.best_refined is not None:
            where = _where(f.best_refined, f.scanned, refined=True)
            line += (f"; best refined (exact, valid_refined) row: "
                     f"{_objective_text(f.best_refined, f.objective_name, refined=True)}"
                     + (f" at {where}" if where else "") + f" (case {f.best_refined.get('case')})")
        lines.append(line)
    else:
        lines.append("best valid row: none (no case found a solution)")
    return lines
