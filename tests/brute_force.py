"""Brute-force Mamdani reference for the fuzzy tests: the aggregated output set sampled on 10^6
points and integrated with the trapezoid rule, written in numpy independently of the kernel
(memberships by np.interp on the term vertices, not the package's membership code)."""

from __future__ import annotations

import numpy as np

from fuzzysmc.fuzzy import FuzzySystem, Gaussian, LeftShoulder, RightShoulder

N_BRUTE = 1_000_001


def np_membership(term, x):
    """Independent numpy membership (np.interp on the vertices; not the kernel's code)."""
    x = np.asarray(x, dtype=float)
    if isinstance(term, Gaussian):
        return np.exp(-0.5 * ((x - term.mean) / term.sigma) ** 2)
    if isinstance(term, LeftShoulder):
        return np.interp(x, [term.a, term.b], [1.0, 0.0])
    if isinstance(term, RightShoulder):
        return np.interp(x, [term.a, term.b], [0.0, 1.0])
    a, b, c, d = term.a, term.b, term.c, term.d
    out = np.zeros_like(x)
    rise = (x >= a) & (x < b)
    out[rise] = (x[rise] - a) / (b - a)
    out[(x >= b) & (x <= c)] = 1.0
    fall = (x > c) & (x <= d)
    out[fall] = (d - x[fall]) / (d - c)
    return out


def brute_aggregate(system: FuzzySystem, x, n: int = N_BRUTE):
    """Aggregated output sets sampled on n points, computed independently in numpy."""
    mu = {}
    for v, xv in zip(system.inputs, x, strict=True):
        xc = min(max(float(xv), v.lo), v.hi)
        for t in v.terms:
            mu[(v.name, t.name)] = float(np_membership(t, np.array([xc]))[0])
    sets = []
    for o in system.outputs:
        y = np.linspace(o.lo, o.hi, n)
        agg = np.zeros(n)
        for r in system.rules:
            cons = dict(r.consequent)
            if o.name not in cons:
                continue
            degrees = []
            for var, term in r.antecedent:
                if term.startswith("not "):
                    degrees.append(1.0 - mu[(var, term[4:])])
                else:
                    degrees.append(mu[(var, term)])
            if r.connective == "and":
                s = min(degrees) if system.and_method == "min" else float(np.prod(degrees))
            elif system.or_method == "max":
                s = max(degrees)
            else:
                s = 0.0
                for d in degrees:
                    s = s + d - s * d
            s *= r.weight
            m = np_membership(o.term(cons[o.name]), y)
            agg = np.maximum(agg, np.minimum(s, m) if system.implication == "min" else s * m)
        sets.append((y, agg, o.default))
    return sets


def brute_defuzz(y, agg, default, method):
    w = 0.5 * (agg[1:] + agg[:-1]) * np.diff(y)
    area = w.sum()
    if area <= 0:
        return default
    if method == "centroid":
        # Exact trapezoid-rule moment of the piecewise-linear interpolant.
        ya, yb, fa, fb = y[:-1], y[1:], agg[:-1], agg[1:]
        moment = np.sum((yb - ya) * (ya * (2 * fa + fb) + yb * (fa + 2 * fb)) / 6.0)
        return moment / area
    if method == "bisector":
        cum = np.concatenate([[0.0], np.cumsum(w)])
        i = int(np.searchsorted(cum, 0.5 * area))
        i = min(max(i, 1), len(y) - 1)
        return y[i - 1] + (0.5 * area - cum[i - 1]) / max(cum[i] - cum[i - 1], 1e-300) * (
            y[i] - y[i - 1])
    top = agg.max()
    return float(np.mean(y[agg >= top - 1e-12 * top]))


def brute_evaluate(system: FuzzySystem, x, n: int = N_BRUTE) -> np.ndarray:
    """Every output of ``system`` at the input vector ``x``, brute force."""
    return np.array([brute_defuzz(y, agg, default, system.defuzzification)
                     for y, agg, default in brute_aggregate(system, x, n)])
