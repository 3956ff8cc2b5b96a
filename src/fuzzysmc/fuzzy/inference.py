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
* output variable ``o``: ints ``[n_terms, first_term, piecewise_linear, n_static, f_static,
  i_cover, f_lines]`` at ``fis_i[H_OFF_OUT + OUT_STRIDE o]``; floats ``[lo, hi, default]`` at
  ``fis_f[F_OFF_OUT + 3 o]``. For a piecewise-linear output, ``fis_f[f_static:+n_static]`` are
  the sorted range ends and term vertices inside the range, and ``fis_i[i_cover + k]`` ..
  ``fis_i[i_cover + k + 1]`` delimit the list (in ``fis_i``) of the global indices of the terms
  that are non-zero on static interval ``k``; entry ``j`` of that list (counted over all
  intervals) is the term there as a line, ``fis_f[f_lines + 3 j : + 3]`` = (value at the
  interval's start, slope, 1 / slope or 0 for a flat line).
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
H_OFF_GROUPS = 22
HEADER_SIZE = 23
OUT_STRIDE = 7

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


@njit(cache=True, error_model="numpy")
def membership(ttype, a, b, c, d, x):
    """Membership degree in [0, 1] of crisp ``x`` in a term of type ``ttype`` with encoded
    parameters ``(a, b, c, d)`` (see the ``TERM_*`` constants)."""
    if ttype == TERM_TRAPEZOID:
        if x < a or x > d:
            return 0.0
        if x < b:
            return (x - a) / (b - a)
        if x <= c:
            return 1.0
        return (d - x) / (d - c)
    if ttype == TERM_LEFT:
        if x <= a:
            return 1.0
        if x >= b:
            return 0.0
        return (b - x) / (b - a)
    if ttype == TERM_RIGHT:
        if x <= a:
            return 0.0
        if x >= b:
            return 1.0
        return (x - a) / (b - a)
    z = (x - a) / b
    return math.exp(-0.5 * z * z)


@njit(cache=True, error_model="numpy")
def membership_slope(ttype, a, b, c, d, x):
    """d mu / dx of a piecewise-linear term at a point that is not one of its vertices."""
    if ttype == TERM_TRAPEZOID:
        if x < a or x > d:
            return 0.0
        if x < b:
            return 1.0 / (b - a)
        if x <= c:
            return 0.0
        return -1.0 / (d - c)
    if x <= a or x >= b:
        return 0.0
    if ttype == TERM_LEFT:
        return -1.0 / (b - a)
    return 1.0 / (b - a)


@njit(cache=True, error_model="numpy")
def membership_array(ttype, params, xs, out):
    """:func:`membership` of every ``xs[i]`` into ``out[i]`` (for plots and the Python API)."""
    a = params[0]
    b = params[1]
    c = params[2]
    d = params[3]
    for i in range(xs.shape[0]):
        out[i] = membership(ttype, a, b, c, d, xs[i])


@njit(cache=True, nogil=True, error_model="numpy")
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

    Notes
    -----
    Written as one function on purpose: any call that passes an array to a helper makes numba
    keep atomic reference-count updates of every array argument, which used to cost more than
    the inference itself. Only scalar helpers are called.
    """
    n_in = fis_i[H_N_IN]
    n_out = fis_i[H_N_OUT]
    n_terms = fis_i[H_N_TERMS]
    off_in = fis_i[H_OFF_IN]
    off_tt = fis_i[H_OFF_TERMS]
    off_tf = fis_i[H_F_OFF_TERMS]

    # Fuzzification, with inputs clamped to their variable's range.
    nan_input = False
    for v in range(n_in):
        x = inputs[v]
        if x != x:
            nan_input = True
        lo = fis_f[2 * v]
        hi = fis_f[2 * v + 1]
        if x < lo:
            x = lo
        elif x > hi:
            x = hi
        nt = fis_i[off_in + 2 * v]
        first = fis_i[off_in + 2 * v + 1]
        for g in range(first, first + nt):
            p = off_tf + 4 * g
            work[g] = membership(fis_i[off_tt + g], fis_f[p], fis_f[p + 1], fis_f[p + 2],
                                 fis_f[p + 3], x)
    off_out = fis_i[H_OFF_OUT]
    first_out_term = fis_i[off_out + 1] if n_out > 0 else n_terms
    for g in range(first_out_term, n_terms):
        work[g] = 0.0

    # Rule firing (rules of the form of eq. 22-23) and max aggregation per output term:
    # max_r min(alpha_r, mu_T) = min(max_r alpha_r, mu_T), likewise for the product.
    and_m = fis_i[H_AND]
    or_m = fis_i[H_OR]
    stride = 1 + n_in + n_out
    off_r = fis_i[H_OFF_RULES]
    off_w = fis_i[H_F_OFF_RULES]
    # Rules are grouped (compile time) by the terms (t0, t1) they require of inputs 0 and 1,
    # so only the cells of non-zero pairs are visited; the last cell holds the other rules.
    off_gr = fis_i[H_OFF_GROUPS]
    n0 = fis_i[off_in]
    first0 = fis_i[off_in + 1]
    n1 = fis_i[off_in + 2] if n_in >= 2 else 0
    first1 = fis_i[off_in + 3] if n_in >= 2 else 0
    for t in range(n0 + 1):
        a0 = work[first0 + t] if t < n0 else 0.0
        if t < n0 and not a0 > 0.0:
            continue
        n_u = n1 + 1 if t < n0 else 1
        for u in range(n_u):
            # In a cell (t, u < n1) both premises are known non-zero "and" premises: start
            # from their conjunction and evaluate only the inputs after them.
            paired = t < n0 and u < n1
            a1 = work[first1 + u] if paired else 0.0
            if paired and not a1 > 0.0:
                continue
            pair = (min(a0, a1) if and_m == AND_MIN else a0 * a1) if paired else 1.0
            v_first = 2 if paired else 0
            cell = 2 * (t * (n1 + 1) + u)
            for r in range(fis_i[off_gr + cell], fis_i[off_gr + cell + 1]):
                base = off_r + r * stride
                conj = fis_i[base] == CONN_AND
                strength = pair if conj else 0.0
                for v in range(v_first, n_in):
                    code = fis_i[base + 1 + v]
                    if code == 0:
                        continue
                    if code > 0:
                        m = work[code - 1]
                    else:
                        m = 1.0 - work[-code - 1]
                    if conj:
                        if m <= 0.0:
                            strength = 0.0
                            break  # stop at the first zero premise
                        if and_m == AND_MIN:
                            if m < strength:
                                strength = m
                        else:
                            strength *= m
                    elif or_m == OR_MAX:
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
    store = method != DEFUZZ_CENTROID  # the centroid needs only the running sums
    clip = fis_i[H_IMPLICATION] == IMP_MIN
    f_off_out = fis_i[H_F_OFF_OUT]
    wb = fis_i[H_W_BREAKS]
    wl = fis_i[H_W_LINES]
    wp = fis_i[H_W_PIECES]
    for o in range(n_out):
        if nan_input:
            outputs[o] = np.nan
            continue
        base_o = off_out + OUT_STRIDE * o
        nt = fis_i[base_o]
        first = fis_i[base_o + 1]
        default = fis_f[f_off_out + 3 * o + 2]
        fired = False
        for g in range(first, first + nt):
            if work[g] > 0.0:
                fired = True
                break
        if not fired:
            outputs[o] = default
            continue
        area = 0.0  # twice the area and six times the first moment: divide once at the end
        moment = 0.0
        n_pieces = 0
        if fis_i[base_o + 2] == 1:
            # Exact: the range is cut at the terms' vertices (sorted at compile time); on each
            # static interval every term is a precompiled line, listed only where non-zero.
            # Inside an interval the extra breakpoints are the clip points, and the crossings
            # of the clipped lines, which the envelope walk below finds.
            n_static = fis_i[base_o + 3]
            f_breaks = fis_i[base_o + 4]
            i_cover = fis_i[base_o + 5]
            f_lines = fis_i[base_o + 6] - 3 * (i_cover + n_static)  # slot of list entry q
            for k in range(n_static - 1):
                x0 = fis_f[f_breaks + k]
                x1 = fis_f[f_breaks + k + 1]
                # Active terms here as lines: value at x0, slope, clip level (the first two
                # also in registers for the common case of a partition).
                n_lines = 0
                v0a = sa = ca = ia = v0b = sb = cb = ib = 0.0
                for q in range(fis_i[i_cover + k], fis_i[i_cover + k + 1]):
                    alpha = work[fis_i[q]]
                    if alpha <= 0.0:
                        continue
                    v0 = fis_f[f_lines + 3 * q]
                    s = fis_f[f_lines + 3 * q + 1]
                    inv_s = fis_f[f_lines + 3 * q + 2]  # no division at run time
                    if not clip:
                        v0 *= alpha
                        s *= alpha
                        alpha = np.inf
                    if n_lines == 0:
                        v0a, sa, ca, ia = v0, s, alpha, inv_s
                    elif n_lines == 1:
                        v0b, sb, cb, ib = v0, s, alpha, inv_s
                    ln = wl + 3 * n_lines
                    work[ln] = v0
                    work[ln + 1] = s
                    work[ln + 2] = alpha
                    n_lines += 1
                if n_lines == 0:
                    continue
                if n_lines <= 2:
                    # Sub-intervals split at the (at most two) clip points; on each, one or
                    # two lines, so at most one crossing.
                    # Clip points only with min implication (a scaled line has no plateau).
                    p1 = x1
                    p2 = x1
                    if clip and sa != 0.0:
                        xc = x0 + (ca - v0a) * ia
                        if xc > x0 and xc < x1:
                            p1 = xc
                    if clip and n_lines == 2 and sb != 0.0:
                        xc = x0 + (cb - v0b) * ib
                        if xc > x0 and xc < x1:
                            if xc < p1:
                                p2 = p1
                                p1 = xc
                            else:
                                p2 = xc
                    for seg in range(3):
                        if seg == 0:
                            a = x0
                            b = p1
                        elif seg == 1:
                            a = p1
                            b = p2
                        else:
                            a = p2
                            b = x1
                        if not b > a:
                            continue
                        sm = 0.5 * (a + b)
                        if v0a + sa * (sm - x0) > ca:
                            fa = ca
                            fb = ca
                        else:
                            fa = v0a + sa * (a - x0)
                            fb = v0a + sa * (b - x0)
                        xm = b
                        fm = fb
                        if n_lines == 2:
                            if v0b + sb * (sm - x0) > cb:
                                ga = cb
                                gb = cb
                            else:
                                ga = v0b + sb * (a - x0)
                                gb = v0b + sb * (b - x0)
                            da = fa - ga
                            db = fb - gb
                            if da <= 0.0 and db <= 0.0:
                                fa = ga
                                fb = gb
                                fm = gb
                            elif da < 0.0 or db < 0.0:
                                t = da / (da - db)
                                xm = a + t * (b - a)
                                fm = fa + t * (fb - fa)
                                fa = max(fa, ga)
                                fb = max(fb, gb)
                        # Exact integrals of mu and y mu over the pieces [a, xm], [xm, b].
                        h1 = xm - a
                        h2 = b - xm
                        area += h1 * (fa + fm) + h2 * (fm + fb)
                        moment += (h1 * (a * (2.0 * fa + fm) + xm * (fa + 2.0 * fm))
                                   + h2 * (xm * (2.0 * fm + fb) + b * (fm + 2.0 * fb)))
                        if store:
                            pq = wp + 4 * n_pieces
                            work[pq] = a
                            work[pq + 1] = xm
                            work[pq + 2] = fa
                            work[pq + 3] = fm
                            work[pq + 4] = xm
                            work[pq + 5] = b
                            work[pq + 6] = fm
                            work[pq + 7] = fb
                        n_pieces += 2
                    continue
                # General case: sorted clip points, then the envelope walk on each piece.
                nb = wb + 1
                for j in range(n_lines):
                    ln = wl + 3 * j
                    s = work[ln + 1]
                    if s != 0.0:
                        xc = x0 + (work[ln + 2] - work[ln]) / s
                        if xc > x0 and xc < x1:
                            i = nb - 1  # insertion keeps the clip points sorted
                            while i > wb and work[i] > xc:
                                work[i + 1] = work[i]
                                i -= 1
                            work[i + 1] = xc
                            nb += 1
                work[wb] = x0
                work[nb] = x1
                nb += 1
                lv = wl + 3 * n_lines  # lines on one sub-interval: value at its start, slope
                for i in range(wb, nb - 1):
                    a = work[i]
                    b = work[i + 1]
                    if not b > a:
                        continue
                    sm = 0.5 * (a + b)
                    cur = 0
                    for j in range(n_lines):
                        ln = wl + 3 * j
                        if work[ln] + work[ln + 1] * (sm - x0) > work[ln + 2]:
                            work[lv + 2 * j] = work[ln + 2]
                            work[lv + 2 * j + 1] = 0.0
                        else:
                            work[lv + 2 * j] = work[ln] + work[ln + 1] * (a - x0)
                            work[lv + 2 * j + 1] = work[ln + 1]
                        vj = work[lv + 2 * j]
                        vc = work[lv + 2 * cur]
                        if vj > vc or (vj == vc and work[lv + 2 * j + 1] > work[lv + 2 * cur + 1]):
                            cur = j
                    # The upper envelope of lines is convex: walk it left to right, switching
                    # to the steeper line that overtakes the current one first.
                    x = a
                    while True:
                        vc0 = work[lv + 2 * cur]
                        sc = work[lv + 2 * cur + 1]
                        fa = vc0 + sc * (x - a)
                        best_x = b
                        best = -1
                        for j in range(n_lines):
                            sj = work[lv + 2 * j + 1]
                            if sj > sc:
                                vjx = work[lv + 2 * j] + sj * (x - a)
                                # Rounding can put the crossing a hair left of x: never back.
                                xc = max(x, x + (fa - vjx) / (sj - sc))
                                if xc < best_x or (xc == best_x and best >= 0
                                                   and sj > work[lv + 2 * best + 1]):
                                    best_x = xc
                                    best = j
                        if best_x > x:
                            # Exact integrals of mu and y mu over the linear piece.
                            fb = vc0 + sc * (best_x - a)
                            h = best_x - x
                            area += h * (fa + fb)
                            moment += h * (x * (2.0 * fa + fb) + best_x * (fa + 2.0 * fb))
                            if store:
                                pq = wp + 4 * n_pieces
                                work[pq] = x
                                work[pq + 1] = best_x
                                work[pq + 2] = fa
                                work[pq + 3] = fb
                            n_pieces += 1
                        if best < 0:
                            break
                        x = best_x
                        cur = best
        else:
            # Non-linear terms: the aggregated set on a uniform grid, trapezoidal rule.
            lo = fis_f[f_off_out + 3 * o]
            hi = fis_f[f_off_out + 3 * o + 1]
            n = fis_i[H_RESOLUTION]
            step = (hi - lo) / (n - 1)
            prev_y = lo
            prev_m = 0.0
            for i in range(n):
                y = lo + i * step if i < n - 1 else hi
                m = 0.0
                for g in range(first, first + nt):
                    alpha = work[g]
                    if alpha <= 0.0:
                        continue
                    p = off_tf + 4 * g
                    mu = membership(fis_i[off_tt + g], fis_f[p], fis_f[p + 1], fis_f[p + 2],
                                    fis_f[p + 3], y)
                    mu = min(mu, alpha) if clip else mu * alpha
                    if mu > m:
                        m = mu
                if i > 0:
                    h = y - prev_y
                    area += h * (prev_m + m)
                    moment += h * (prev_y * (2.0 * prev_m + m) + y * (prev_m + 2.0 * m))
                    if store:
                        pq = wp + 4 * n_pieces
                        work[pq] = prev_y
                        work[pq + 1] = y
                        work[pq + 2] = prev_m
                        work[pq + 3] = m
                    n_pieces += 1
                prev_y = y
                prev_m = m
        if not area > 0.0:
            outputs[o] = default
        elif method == DEFUZZ_CENTROID:
            outputs[o] = moment / (3.0 * area)
        elif method == DEFUZZ_BISECTOR:
            # The point that halves the area. Where the half is reached on a zero-membership
            # gap (any point of it halves the area), the middle of the gap, so that mirrored
            # systems give mirrored results: y_lo / y_hi are where the running area reaches
            # half -/+ a rounding tolerance.
            half = 0.25 * area
            tol = 1e-12 * half
            acc = 0.0
            y_lo = work[wp]
            y_hi = work[wp + 4 * (n_pieces - 1) + 1]
            found_lo = False
            for i in range(n_pieces):
                q = wp + 4 * i
                ya = work[q]
                fa = work[q + 2]
                fb = work[q + 3]
                h = work[q + 1] - ya
                a_i = 0.5 * h * (fa + fb)
                if a_i > 0.0:
                    slope = (fb - fa) / h
                    for side in range(2):
                        target = half - tol if side == 0 else half + tol
                        if (side == 0 and found_lo) or acc + a_i < target:
                            continue
                        if side == 1 and acc + a_i == target:
                            continue
                        r = max(target - acc, 0.0)
                        # fa u + slope u^2 / 2 = r for u in [0, h], cancellation-free form.
                        den = fa + math.sqrt(max(fa * fa + 2.0 * slope * r, 0.0))
                        u = 2.0 * r / den if den > 0.0 else 0.0
                        y = ya + min(max(u, 0.0), h)
                        if side == 0:
                            y_lo = y
                            found_lo = True
                        else:
                            y_hi = y
                    if acc + a_i > half + tol:
                        break
                acc += a_i
            outputs[o] = 0.5 * (y_lo + y_hi)
        else:
            # Mean of maxima: centroid of the set where mu is maximal (mean of its points if it
            # has no length), as MATLAB and scikit-fuzzy define it on their grids.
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
            outputs[o] = first_moment / length if length > 0.0 else point_sum / n_points


@njit(cache=True, nogil=True, error_model="numpy")
def _infer_rows(fis_i, fis_f, inputs2d, outputs2d, start, stop):
    work = np.empty(fis_i[H_WORK_SIZE])
    x = np.empty(inputs2d.shape[1])
    y = np.empty(outputs2d.shape[1])
    for i in range(start, stop):
        for j in range(x.shape[0]):
            x[j] = inputs2d[i, j]
        infer(fis_i, fis_f, work, x, y)
        for j in range(y.shape[0]):
            outputs2d[i, j] = y[j]


@njit(cache=True, parallel=True, error_model="numpy")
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
