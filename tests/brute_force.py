"""Brute-force Mamdani reference for the fuzzy tests: the aggregated output set sampled on 10^6
points and integrated with the trapezoid rule, written in numpy independently of the kernel
(memberships by np.interp on the term vertices, not the package's membership code)."""

from __future__ import annotations

import numpy as np

from fuzzysmc.fuzzy import (
    Bell,
    DiffSigmoid,
    FuzzySystem,
    Gaussian,
    Gaussian2,
    LeftShoulder,
    LinearS,
    LinearZ,
    PiShape,
    ProdSigmoid,
    RightShoulder,
    Sigmoid,
    SShape,
    ZShape,
)

N_BRUTE = 1_000_001


def _np_sig(a, c, x):
    return 1.0 / (1.0 + np.exp(-a * (x - c)))


def _np_smf(a, b, x):
    # MATLAB smf.m, written from its documented formula.
    if a >= b:
        return (x >= (a + b) / 2).astype(float)
    y = np.where(x <= a, 0.0, 1.0)
    m1 = (a < x) & (x <= (a + b) / 2)
    m2 = ((a + b) / 2 < x) & (x <= b)
    y[m1] = 2 * ((x[m1] - a) / (b - a)) ** 2
    y[m2] = 1 - 2 * ((x[m2] - b) / (b - a)) ** 2
    return y


def np_membership(term, x):
    """Independent numpy membership (np.interp on the vertices, MATLAB's documented formulas;
    not the kernel's code)."""
    x = np.atleast_1d(np.asarray(x, dtype=float))
    if isinstance(term, Gaussian2):
        left = np.where(x <= term.c1, np.exp(-0.5 * ((x - term.c1) / term.sigma1) ** 2), 1.0)
        right = np.where(x >= term.c2, np.exp(-0.5 * ((x - term.c2) / term.sigma2) ** 2), 1.0)
        return left * right
    if isinstance(term, Bell):
        return 1.0 / (1.0 + np.abs((x - term.c) / term.a) ** (2 * term.b))
    if isinstance(term, Sigmoid):
        return _np_sig(term.a, term.c, x)
    if isinstance(term, DiffSigmoid):
        return np.abs(_np_sig(term.a1, term.c1, x) - _np_sig(term.a2, term.c2, x))
    if isinstance(term, ProdSigmoid):
        return _np_sig(term.a1, term.c1, x) * _np_sig(term.a2, term.c2, x)
    if isinstance(term, SShape):
        return _np_smf(term.a, term.b, x)
    if isinstance(term, ZShape):
        return 1.0 - _np_smf(term.a, term.b, x) if term.a < term.b else \
            (x <= (term.a + term.b) / 2).astype(float)
    if isinstance(term, PiShape):
        return _np_smf(term.a, term.b, x) * (1.0 - _np_smf(term.c, term.d, x))
    if isinstance(term, LinearS):
        return (x >= term.a).astype(float) if term.a == term.b else \
            np.interp(x, [term.a, term.b], [0.0, 1.0])
    if isinstance(term, LinearZ):
        return (x < term.a).astype(float) if term.a == term.b else \
            np.interp(x, [term.a, term.b], [1.0, 0.0])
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
        for i, t in enumerate(v.terms):
            mu[(v.name, i)] = float(np_membership(t, np.array([xc]))[0])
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
                    degrees.append(1.0 - mu[(var, system.input(var).index(term[4:]))])
                else:
                    degrees.append(mu[(var, system.input(var).index(term))])
            if r.connective == "and":
                s = min(degrees) if system.and_method == "min" else float(np.prod(degrees))
            elif system.or_method == "max":
                s = max(degrees)
            else:
                s = 0.0
                for d in degrees:
                    s = s + d - s * d
            s *= r.weight
            name = cons[o.name]
            if name.startswith("not "):
                m = 1.0 - np_membership(o.term(name[4:]), y)
            else:
                m = np_membership(o.term(name), y)
            v = np.minimum(s, m) if system.implication == "min" else s * m
            if system.aggregation == "max":
                agg = np.maximum(agg, v)
            elif system.aggregation == "sum":
                agg = agg + v
            else:
                agg = agg + v - agg * v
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
    at_top = y[agg >= top - 1e-12 * top]
    if method == "som":
        return float(at_top.min())
    if method == "lom":
        return float(at_top.max())
    return float(np.mean(at_top))


def sugeno_evaluate(system: FuzzySystem, x) -> np.ndarray:
    """MATLAB's Sugeno output, sum_r w_r z_r / sum_r w_r (wtaver) or sum_r w_r z_r (wtsum),
    written directly from the documentation."""
    xc = [min(max(float(xv), v.lo), v.hi) for v, xv in zip(system.inputs, x, strict=True)]
    mu = {(v.name, i): float(np_membership(t, np.array([xi]))[0])
          for v, xi in zip(system.inputs, xc, strict=True) for i, t in enumerate(v.terms)}
    out = []
    for o in system.outputs:
        num = den = 0.0
        for r in system.rules:
            cons = dict(r.consequent)
            if o.name not in cons:
                continue
            d = [1.0 - mu[(v, system.input(v).index(t[4:]))] if t.startswith("not ")
                 else mu[(v, system.input(v).index(t))] for v, t in r.antecedent]
            if r.connective == "and":
                w = min(d) if system.and_method == "min" else float(np.prod(d))
            elif system.or_method == "max":
                w = max(d)
            else:
                w = 0.0
                for di in d:
                    w = w + di - w * di
            w *= r.weight
            p = o.term(cons[o.name]).params()
            z = p[0] if len(p) == 1 else float(np.dot(p[:-1], xc) + p[-1])
            num += w * z
            den += w
        if den <= 0:
            out.append(o.default)
        else:
            out.append(num / den if system.defuzzification == "wtaver" else num)
    return np.array(out)


def brute_evaluate(system: FuzzySystem, x, n: int = N_BRUTE) -> np.ndarray:
    """Every output of ``system`` at the input vector ``x``, brute force."""
    return np.array([brute_defuzz(y, agg, default, system.defuzzification)
                     for y, agg, default in brute_aggregate(system, x, n)])


def matlab_evalfis(system: FuzzySystem, x, n: int = 101) -> np.ndarray:
    """MATLAB's evalfis, written from its C source (evaluate.c, defuzz.c of the Fuzzy Logic
    Toolbox): firing strengths times weights; no rule fires at all -> the middle of every
    output's range; Sugeno: sum_r w_r z_r / sum_r w_r over *all* rules (z_r = 0 where a rule
    does not conclude on the output); Mamdani: the aggregated set on n points lo + step i,
    then sums (centroid, bisector) or comparisons with the maximum (mom, som, lom)."""
    xc = [min(max(float(xv), v.lo), v.hi) for v, xv in zip(system.inputs, x, strict=True)]
    mu = {(v.name, i): float(np_membership(t, np.array([xi]))[0])
          for v, xi in zip(system.inputs, xc, strict=True) for i, t in enumerate(v.terms)}
    strengths = []
    for r in system.rules:
        d = [1.0 - mu[(v, system.input(v).index(t[4:]))] if t.startswith("not ")
             else mu[(v, system.input(v).index(t))] for v, t in r.antecedent]
        if r.connective == "and":
            w = min(d) if system.and_method == "min" else float(np.prod(d))
        elif system.or_method == "max":
            w = max(d)
        else:
            w = 0.0
            for di in d:
                w = w + di - w * di
        strengths.append(w * r.weight)
    total_w = float(sum(strengths))
    out = []
    for o in system.outputs:
        mid = (o.lo + o.hi) / 2
        if total_w == 0:
            out.append(mid)
            continue
        if system.fis_type == "sugeno":
            num = 0.0
            for r, w in zip(system.rules, strengths, strict=True):
                cons = dict(r.consequent)
                if o.name in cons:
                    p = o.term(cons[o.name]).params()
                    z = p[0] if len(p) == 1 else float(np.dot(p[:-1], xc) + p[-1])
                    num += w * z
            out.append(num / total_w if system.defuzzification == "wtaver" else num)
            continue
        step = (o.hi - o.lo) / (n - 1)
        y = o.lo + step * np.arange(n)
        agg = np.zeros(n)
        for r, w in zip(system.rules, strengths, strict=True):
            cons = dict(r.consequent)
            if o.name not in cons:
                continue
            name = cons[o.name]
            if name.startswith("not "):
                m = 1.0 - np_membership(o.term(name[4:]), y)
            else:
                m = np_membership(o.term(name), y)
            v = np.minimum(w, m) if system.implication == "min" else w * m
            if system.aggregation == "max":
                agg = np.maximum(agg, v)
            elif system.aggregation == "sum":
                agg = agg + v
            else:
                agg = agg + v - agg * v
        total = float(np.sum(agg))
        method = system.defuzzification
        if total == 0:
            out.append(mid)
        elif method == "centroid":
            out.append(float(np.sum(agg * y)) / total)
        elif method == "bisector":
            k = int(np.argmax(np.cumsum(agg) >= total / 2))
            out.append(o.lo + step * k)
        else:
            idx = np.flatnonzero(agg == agg.max())
            if method == "mom":
                out.append(o.lo + step * idx.mean())
            elif method == "som":
                out.append(o.lo + step * idx[np.argmin(np.abs(y[idx]))])
            else:
                out.append(o.lo + step * idx[np.argmax(np.abs(y[idx]))])
    return np.array(out)
