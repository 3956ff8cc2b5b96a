"""Compiled Mamdani inference over a flat encoding of a fuzzy system, with an exact centroid.

This module is the only implementation of fuzzification, rule firing, implication, aggregation
and defuzzification in fuzzysmc. :class:`fuzzysmc.fuzzy.FuzzySystem` builds the flat encoding
(:meth:`FuzzySystem.compile`), the compiled controllers call :func:`infer` from inside their own
kernels, and :meth:`FuzzySystem.evaluate` calls :func:`infer_batch`, which runs :func:`infer` row
by row, so both paths return bit-identical numbers.

Exact defuzzification
---------------------
Aggregation is ``max``, so rules sharing an output term are merged first: with min implication
``max_r min(alpha_r, mu_T) = min(max_r alpha_r, mu_T)`` and with product implication
``max_r alpha_r mu_T = (max_r alpha_r) mu_T``. The aggregated set is the upper envelope of one
clipped (or scaled) membership function per output term. When every term of the output is
piecewise linear, the envelope is piecewise linear too: its breakpoints are the term vertices, the
clip points and the pairwise crossings of the clipped terms. The kernel sorts the vertices and clip
points, walks the upper envelope of the (linear) pieces inside every interval between them (which
finds the crossings), and integrates ``mu`` and ``y mu`` exactly over each linear piece. Centroid,
bisector and mean of maxima are then exact up to rounding. Outputs that have a Gaussian term are
integrated on a uniform grid of ``resolution`` points with the trapezoidal rule instead.

Flat encoding
-------------
``fis_i`` (int64) starts with a header (``H_*`` indices below), ``fis_f`` (float64) holds the
numbers. Terms are numbered globally, input variables' terms first, then the outputs' terms.

* input variable ``v``: ints ``[n_terms, first_term]`` at ``fis_i[H_OFF_IN + 2 v]``;
  floats ``[lo, hi]`` at ``fis_f[2 v]``.
* output variable ``o``: ints ``[n_terms, first_term, piecewise_linear]`` at
  ``fis_i[H_OFF_OUT + 3 o]``; floats ``[lo, hi, default]`` at ``fis_f[F_OFF_OUT + 3 o]``.
* term ``g``: type ``fis_i[H_OFF_TERMS + g]`` (``TERM_*``), parameters
  ``fis_f[F_OFF_TERMS + 4 g : + 4]``.
* rule ``r`` (stride ``1 + n_in + n_out``): connective (``CONN_AND`` / ``CONN_OR``), then per
  input the global term index + 1 (0: input not used, negative: ``not``), then per output the
  global term index + 1 (0: output not set); weight ``fis_f[F_OFF_RULES + r]``.

The scratch array ``work`` holds, in order: the membership degree of every input term and the
aggregated activation ``alpha`` of every output term (one slot per global term), the breakpoints,
the lines of one interval and the linear pieces ``(ya, yb, fa, fb)`` of the aggregated set.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

# --- header of fis_i -------------------------------------------------------------------------
MAGIC = 0x46534D43  # "FSMC"
H_MAGIC = 0
H_N_IN = 1
H_N_OUT = 2
H_N_RULES = 3
H_AND = 4
H_OR = 5
H_IMPLICATION = 6
H_AGGREGATION = 7
H_DEFUZZ = 8
H_N_TERMS = 9
H_OFF_IN = 10
H_OFF_OUT = 11
H_OFF_TERMS = 12
H_OFF_RULES = 13
H_WORK_SIZE = 14
H_RESOLUTION = 15
H_W_BREAKS = 16
H_W_LINES = 17
H_W_PIECES = 18
H_F_OFF_OUT = 19
H_F_OFF_TERMS = 20
H_F_OFF_RULES = 21
HEADER_SIZE = 22

# --- method codes ----------------------------------------------------------------------------
AND_MIN, AND_PROD = 0, 1
OR_MAX, OR_PROBOR = 0, 1
IMP_MIN, IMP_PROD = 0, 1
AGG_MAX = 0
DEFUZZ_CENTROID, DEFUZZ_BISECTOR, DEFUZZ_MOM = 0, 1, 2
CONN_AND, CONN_OR = 0, 1

AND_CODES = {"min": AND_MIN, "prod": AND_PROD}
OR_CODES = {"max": OR_MAX, "probor": OR_PROBOR}
IMPLICATION_CODES = {"min": IMP_MIN, "prod": IMP_PROD}
AGGREGATION_CODES = {"max": AGG_MAX}
DEFUZZ_CODES = {"centroid": DEFUZZ_CENTROID, "bisector": DEFUZZ_BISECTOR, "mom": DEFUZZ_MOM}

# --- term types (parameters in fis_f, 4 slots each) --------------------------------------------
TERM_TRAPEZOID = 0  # (a, b, c, d), a <= b <= c <= d; a triangle has b == c
TERM_LEFT = 1       # (a, b): 1 for x <= a, linear down to 0 at b
TERM_RIGHT = 2      # (a, b): 0 for x <= a, linear up to 1 at b
TERM_GAUSS = 3      # (mean, sigma)

# Relative tolerance used to recognise the maximum plateau in the mean of maxima.
_MOM_RTOL = 1e-12


@njit(cache=True, inline="always")
def membership(ttype, f, off, x):
    """Membership degree in [0, 1] of crisp ``x`` in the term stored at ``f[off:off + 4]``."""
    if ttype == TERM_TRAPEZOID:
        a = f[off]
        b = f[off + 1]
        c = f[off + 2]
        d = f[off + 3]
        if x < a or x > d:
            return 0.0
        if x < b:
            return (x - a) / (b - a)
        if x <= c:
            return 1.0
        return (d - x) / (d - c)
    if ttype == TERM_LEFT:
        a = f[off]
        b = f[off + 1]
        if x <= a:
            return 1.0
        if x >= b:
            return 0.0
        return (b - x) / (b - a)
    if ttype == TERM_RIGHT:
        a = f[off]
        b = f[off + 1]
        if x <= a:
            return 0.0
        if x >= b:
            return 1.0
        return (x - a) / (b - a)
    z = (x - f[off]) / f[off + 1]
    return math.exp(-0.5 * z * z)


@njit(cache=True, inline="always")
def _membership_slope(ttype, f, off, x):
    """d mu / dx of a piecewise-linear term at a point that is not one of its vertices."""
    if ttype == TERM_TRAPEZOID:
        a = f[off]
        b = f[off + 1]
        c = f[off + 2]
        d = f[off + 3]
        if x < a or x > d:
            return 0.0
        if x < b:
            return 1.0 / (b - a)
        if x <= c:
            return 0.0
        return -1.0 / (d - c)
    a = f[off]
    b = f[off + 1]
    if x <= a or x >= b:
        return 0.0
    if ttype == TERM_LEFT:
        return -1.0 / (b - a)
    return 1.0 / (b - a)


@njit(cache=True)
def membership_array(ttype, params, xs, out):
    """Vectorised :func:`membership` for one term (used by plotting and the Python API)."""
    for i in range(xs.shape[0]):
        out[i] = membership(ttype, params, 0, xs[i])


@njit(cache=True, inline="always")
def _push_break(work, n, lo, hi, x):
    if x > lo and x < hi:
        work[n] = x
        return n + 1
    return n


@njit(cache=True)
def _pieces_linear(fis_i, fis_f, work, o):
    """Write the linear pieces of output ``o``'s aggregated set into ``work``; return count."""
    base_o = fis_i[H_OFF_OUT] + 3 * o
    n_terms = fis_i[base_o]
    first = fis_i[base_o + 1]
    lo = fis_f[fis_i[H_F_OFF_OUT] + 3 * o]
    hi = fis_f[fis_i[H_F_OFF_OUT] + 3 * o + 1]
    imp = fis_i[H_IMPLICATION]
    off_tt = fis_i[H_OFF_TERMS]
    off_tf = fis_i[H_F_OFF_TERMS]
    wb = fis_i[H_W_BREAKS]
    wl = fis_i[H_W_LINES]
    wp = fis_i[H_W_PIECES]

    # Breakpoints: range ends, vertices and clip points of the active terms.
    nb = wb
    work[nb] = lo
    nb += 1
    work[nb] = hi
    nb += 1
    for k in range(n_terms):
        g = first + k
        alpha = work[g]
        if alpha <= 0.0:
            continue
        tt = fis_i[off_tt + g]
        p = off_tf + 4 * g
        clip = imp == IMP_MIN and alpha < 1.0
        if tt == TERM_TRAPEZOID:
            a = fis_f[p]
            b = fis_f[p + 1]
            c = fis_f[p + 2]
            d = fis_f[p + 3]
            nb = _push_break(work, nb, lo, hi, a)
            nb = _push_break(work, nb, lo, hi, b)
            nb = _push_break(work, nb, lo, hi, c)
            nb = _push_break(work, nb, lo, hi, d)
            if clip:
                if b > a:
                    nb = _push_break(work, nb, lo, hi, a + alpha * (b - a))
                if d > c:
                    nb = _push_break(work, nb, lo, hi, d - alpha * (d - c))
        else:
            a = fis_f[p]
            b = fis_f[p + 1]
            nb = _push_break(work, nb, lo, hi, a)
            nb = _push_break(work, nb, lo, hi, b)
            if clip and b > a:
                if tt == TERM_LEFT:
                    nb = _push_break(work, nb, lo, hi, b - alpha * (b - a))
                else:
                    nb = _push_break(work, nb, lo, hi, a + alpha * (b - a))
    # Insertion sort: a few tens of points at most.
    for i in range(wb + 1, nb):
        v = work[i]
        j = i - 1
        while j >= wb and work[j] > v:
            work[j + 1] = work[j]
            j -= 1
        work[j + 1] = v

    n_pieces = 0
    for i in range(wb, nb - 1):
        x0 = work[i]
        x1 = work[i + 1]
        if not x1 > x0:
            continue
        xm = 0.5 * (x0 + x1)
        # Every active term is linear on (x0, x1): store it as value at x0 and slope.
        n_lines = 0
        for k in range(n_terms):
            g = first + k
            alpha = work[g]
            if alpha <= 0.0:
                continue
            tt = fis_i[off_tt + g]
            p = off_tf + 4 * g
            v = membership(tt, fis_f, p, xm)
            s = _membership_slope(tt, fis_f, p, xm)
            if imp == IMP_MIN:
                if v > alpha:
                    v = alpha
                    s = 0.0
            else:
                v *= alpha
                s *= alpha
            work[wl + 2 * n_lines] = v - s * (xm - x0)
            work[wl + 2 * n_lines + 1] = s
            n_lines += 1
        # Upper envelope of the lines on [x0, x1]: it is convex, so walk it left to right,
        # switching to the steeper line that overtakes the current one first.
        cur = 0
        for j in range(1, n_lines):
            vj = work[wl + 2 * j]
            vc = work[wl + 2 * cur]
            if vj > vc or (vj == vc and work[wl + 2 * j + 1] > work[wl + 2 * cur + 1]):
                cur = j
        x = x0
        while True:
            vc0 = work[wl + 2 * cur]
            sc = work[wl + 2 * cur + 1]
            vcx = vc0 + sc * (x - x0)
            best_x = x1
            best = -1
            for j in range(n_lines):
                sj = work[wl + 2 * j + 1]
                if sj > sc:
                    vjx = work[wl + 2 * j] + sj * (x - x0)
                    # Rounding can put the crossing a hair left of x: never walk back.
                    xc = max(x, x + (vcx - vjx) / (sj - sc))
                    if xc < best_x or (xc == best_x and best >= 0
                                       and sj > work[wl + 2 * best + 1]):
                        best_x = xc
                        best = j
            if best_x > x:
                q = wp + 4 * n_pieces
                work[q] = x
                work[q + 1] = best_x
                work[q + 2] = vcx
                work[q + 3] = vc0 + sc * (best_x - x0)
                n_pieces += 1
            if best < 0:
                break
            x = best_x
            cur = best
    return n_pieces


@njit(cache=True)
def _pieces_grid(fis_i, fis_f, work, o):
    """Aggregated set of output ``o`` sampled on a uniform grid, as linear pieces."""
    base_o = fis_i[H_OFF_OUT] + 3 * o
    n_terms = fis_i[base_o]
    first = fis_i[base_o + 1]
    lo = fis_f[fis_i[H_F_OFF_OUT] + 3 * o]
    hi = fis_f[fis_i[H_F_OFF_OUT] + 3 * o + 1]
    imp = fis_i[H_IMPLICATION]
    off_tt = fis_i[H_OFF_TERMS]
    off_tf = fis_i[H_F_OFF_TERMS]
    wp = fis_i[H_W_PIECES]
    n = fis_i[H_RESOLUTION]
    h = (hi - lo) / (n - 1)
    prev_y = lo
    prev_m = 0.0
    for i in range(n):
        y = lo + i * h if i < n - 1 else hi
        m = 0.0
        for k in range(n_terms):
            g = first + k
            alpha = work[g]
            if alpha <= 0.0:
                continue
            v = membership(fis_i[off_tt + g], fis_f, off_tf + 4 * g, y)
            if imp == IMP_MIN:
                v = min(v, alpha)
            else:
                v *= alpha
            if v > m:
                m = v
        if i > 0:
            q = wp + 4 * (i - 1)
            work[q] = prev_y
            work[q + 1] = y
            work[q + 2] = prev_m
            work[q + 3] = m
        prev_y = y
        prev_m = m
    return n - 1


@njit(cache=True)
def _defuzzify(method, work, wp, n_pieces, default):
    """Crisp value of the aggregated set given as linear pieces ``(ya, yb, fa, fb)``."""
    area = 0.0
    moment = 0.0
    for i in range(n_pieces):
        q = wp + 4 * i
        ya = work[q]
        yb = work[q + 1]
        fa = work[q + 2]
        fb = work[q + 3]
        h = yb - ya
        area += 0.5 * h * (fa + fb)
        moment += h * (ya * (2.0 * fa + fb) + yb * (fa + 2.0 * fb)) / 6.0
    if not area > 0.0:
        return default
    if method == DEFUZZ_CENTROID:
        return moment / area
    if method == DEFUZZ_BISECTOR:
        half = 0.5 * area
        acc = 0.0
        for i in range(n_pieces):
            q = wp + 4 * i
            ya = work[q]
            yb = work[q + 1]
            fa = work[q + 2]
            fb = work[q + 3]
            h = yb - ya
            a_i = 0.5 * h * (fa + fb)
            if acc + a_i >= half and a_i > 0.0:
                r = half - acc
                slope = (fb - fa) / h
                # Solve fa u + slope u^2 / 2 = r for u in [0, h], in the cancellation-free form.
                u = 2.0 * r / (fa + math.sqrt(max(fa * fa + 2.0 * slope * r, 0.0)))
                return ya + min(max(u, 0.0), h)
            acc += a_i
        return work[wp + 4 * (n_pieces - 1) + 1]
    # Mean of maxima: centroid of the set where mu is maximal (mean of its points if it has no
    # length), as MATLAB and scikit-fuzzy define it on their grids.
    top = 0.0
    for i in range(n_pieces):
        q = wp + 4 * i
        top = max(top, work[q + 2], work[q + 3])
    tol = _MOM_RTOL * top
    length = 0.0
    first_moment = 0.0
    n_points = 0
    point_sum = 0.0
    last_point = -np.inf
    for i in range(n_pieces):
        q = wp + 4 * i
        ya = work[q]
        yb = work[q + 1]
        fa_top = work[q + 2] >= top - tol
        fb_top = work[q + 3] >= top - tol
        if fa_top and fb_top:
            length += yb - ya
            first_moment += 0.5 * (yb * yb - ya * ya)
        if fa_top and ya != last_point:
            point_sum += ya
            n_points += 1
            last_point = ya
        if fb_top and yb != last_point:
            point_sum += yb
            n_points += 1
            last_point = yb
    if length > 0.0:
        return first_moment / length
    return point_sum / n_points


@njit(cache=True, nogil=True)
def infer(fis_i, fis_f, work, inputs, outputs):
    """Evaluate one crisp input vector (allocation-free).

    Parameters
    ----------
    fis_i : int64[:]
        Integer part of the compiled system (:attr:`CompiledFIS.ints`).
    fis_f : float64[:]
        Float part of the compiled system (:attr:`CompiledFIS.floats`).
    work : float64[:]
        Scratch, length >= :attr:`CompiledFIS.work_size`; overwritten.
    inputs : float64[:]
        ``(n_in,)`` crisp inputs in the variables' units; clamped to each variable's range.
        A NaN input makes every output NaN.
    outputs : float64[:]
        ``(n_out,)`` written: crisp outputs; an output for which no rule fires gets its
        variable's default value.
    """
    n_in = fis_i[H_N_IN]
    n_out = fis_i[H_N_OUT]
    n_rules = fis_i[H_N_RULES]
    n_terms = fis_i[H_N_TERMS]
    off_in = fis_i[H_OFF_IN]
    off_tt = fis_i[H_OFF_TERMS]
    off_tf = fis_i[H_F_OFF_TERMS]

    # Fuzzification, with inputs clamped to their variable's range.
    for v in range(n_in):
        x = inputs[v]
        if x != x:
            for o in range(n_out):
                outputs[o] = np.nan
            return
        lo = fis_f[2 * v]
        hi = fis_f[2 * v + 1]
        if x < lo:
            x = lo
        elif x > hi:
            x = hi
        nt = fis_i[off_in + 2 * v]
        first = fis_i[off_in + 2 * v + 1]
        for k in range(first, first + nt):
            work[k] = membership(fis_i[off_tt + k], fis_f, off_tf + 4 * k, x)
    first_out_term = fis_i[fis_i[H_OFF_OUT] + 1] if n_out > 0 else n_terms
    for g in range(first_out_term, n_terms):
        work[g] = 0.0

    # Rule firing and max aggregation per output term (eq. 22-23 are rules of this form).
    and_m = fis_i[H_AND]
    or_m = fis_i[H_OR]
    stride = 1 + n_in + n_out
    off_r = fis_i[H_OFF_RULES]
    off_w = fis_i[H_F_OFF_RULES]
    for r in range(n_rules):
        base = off_r + r * stride
        conj = fis_i[base] == CONN_AND
        strength = 1.0 if conj else 0.0
        for v in range(n_in):
            code = fis_i[base + 1 + v]
            if code == 0:
                continue
            if code > 0:
                m = work[code - 1]
            else:
                m = 1.0 - work[-code - 1]
            if conj:
                if and_m == AND_MIN:
                    if m < strength:
                        strength = m
                else:
                    strength *= m
            else:
                if or_m == OR_MAX:
                    if m > strength:
                        strength = m
                else:
                    strength = strength + m - strength * m
        strength *= fis_f[off_w + r]
        if strength <= 0.0:
            continue
        for o in range(n_out):
            code = fis_i[base + 1 + n_in + o]
            if code > 0 and strength > work[code - 1]:
                work[code - 1] = strength

    # Defuzzification, one output at a time.
    method = fis_i[H_DEFUZZ]
    wp = fis_i[H_W_PIECES]
    off_out = fis_i[H_OFF_OUT]
    f_off_out = fis_i[H_F_OFF_OUT]
    for o in range(n_out):
        nt = fis_i[off_out + 3 * o]
        first = fis_i[off_out + 3 * o + 1]
        default = fis_f[f_off_out + 3 * o + 2]
        fired = False
        for g in range(first, first + nt):
            if work[g] > 0.0:
                fired = True
                break
        if not fired:
            outputs[o] = default
            continue
        if fis_i[off_out + 3 * o + 2] == 1:
            n_pieces = _pieces_linear(fis_i, fis_f, work, o)
        else:
            n_pieces = _pieces_grid(fis_i, fis_f, work, o)
        outputs[o] = _defuzzify(method, work, wp, n_pieces, default)


@njit(cache=True, nogil=True)
def _infer_rows(fis_i, fis_f, inputs2d, outputs2d, start, stop):
    work = np.empty(fis_i[H_WORK_SIZE])
    for i in range(start, stop):
        infer(fis_i, fis_f, work, inputs2d[i], outputs2d[i])


@njit(cache=True, parallel=True)
def infer_batch(fis_i, fis_f, inputs2d, outputs2d):
    """Evaluate every row of ``inputs2d`` (n, n_in) into ``outputs2d`` (n, n_out).

    Rows are split into contiguous chunks run in parallel, each with its own scratch array; every
    row goes through :func:`infer`, so the numbers are identical to the scalar path.
    """
    n = inputs2d.shape[0]
    n_chunks = min(n, 64)
    if n_chunks == 0:
        return
    size = (n + n_chunks - 1) // n_chunks
    for c in prange(n_chunks):
        start = c * size
        stop = min(n, start + size)
        if start < stop:
            _infer_rows(fis_i, fis_f, inputs2d, outputs2d, start, stop)
