"""Starts from another case's optimum: the decision vector of an analytic optimum read back from
its row (the inverse of report.describe_columns and threed's columns for the free variables of a
planet target), so that a case can be solved from a neighbouring case's answer (the porkchop
polish of astral.scan.polish: CaseSolver.solve_seeded)."""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..tables import number


@dataclass(frozen=True)
class Seeded:
    """A scan payload: the case's scenario solved from the optima of the rows in `seeds` (the
    CSV rows of other cases of the same shape, dicts of strings or numbers) instead of its grid's
    starts (CaseSolver.solve_many)."""
    scenario: object
    seeds: tuple = field(default_factory=tuple)


def start_of_row(sh, row, val):
    """x (in Shape.free's order) of the analytic optimum that `row` describes -- its columns
    epsilon, angle_deg / arcs[i]_angle_deg, elevation_deg / arc{i}_elevation_deg, revs /
    arc{i}_revs, vinf_kms, vinf_angle_deg, vinf_elevation_deg -- for the shape sh of the case
    being solved (val: its fixed quantities, Optimizer.case_values). None when a column is
    missing or not a number (a row without a solution), or sh has a variable no row gives."""
    multi = len(sh.arcs) > 1
    eps = number(row, "epsilon")
    if eps is None or eps <= 0.0:
        return None
    x = []
    for key in sh.free:
        i = key[len(key.rstrip("0123456789")):]
        if key == "eps":
            v = math.log(eps)
        elif key.startswith("beta"):
            v = number(row, f"arc{i}_angle_deg" if multi else "angle_deg")
            v = None if v is None else math.radians(v)
        elif key.startswith("gamma"):
            v = number(row, f"arc{i}_elevation_deg" if multi else "elevation_deg")
            v = None if v is None else math.radians(v)
        elif key.startswith("len"):
            revs = number(row, f"arc{i}_revs" if multi else "revs")
            v = None if revs is None else 2.0 * math.pi * revs * (eps if sh.arcs[int(i)] == "thrust" else 1.0)
        elif key == "vinf":
            v = number(row, "vinf_kms")
            v = None if v is None else v / val["V_kms"]
        elif key in ("vang", "vdec"):
            v = number(row, "vinf_angle_deg" if key == "vang" else "vinf_elevation_deg")
            v = None if v is None else math.radians(v)
        else:
            return None
        if v is None:
            return None
        x.append(v)
    return np.array(x, float)
