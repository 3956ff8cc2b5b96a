"""Compiled fuzzy inference (Mamdani and Sugeno) over a flat encoding of a fuzzy system.

This module is the only implementation of fuzzification, rule firing, implication, aggregation
and defuzzification in fuzzysmc. :meth:`fuzzysmc.fuzzy.FuzzySystem.compile` builds the flat
encoding with :func:`encode_header` (the layout below is defined here and nowhere else), the
compiled controllers call :func:`infer` from inside their own kernels, and
:meth:`FuzzySystem.evaluate` calls :func:`infer_batch`, which runs :func:`infer` row by row, so
both paths return bit-identical numbers.

Paths inside :func:`infer`
--------------------------
* **Fast cells** (``fast_inputs``): two inputs, each a uniform triangular partition, every rule
  an "and" of one term of each. After clamping, only the two terms of the input's cell are
  non-zero; the cell is found by arithmetic (one multiplication, one correction step against
  the stored peaks), and only the (at most four) rules of those cells are fired. The
  memberships use the same formulas as the general path, so the firing strengths are identical.
  :func:`infer_fast` is this path, with the fast centroid or Sugeno outputs, as one small
  function; :func:`infer` runs it for such systems.
* **Fast centroid** (``MODE_FAST``): a Mamdani output with max aggregation, centroid and a uniform
  triangular partition spanning exactly its range. Between two neighbouring peaks only those two
  terms are non-zero, so the area and moment of each interval have a closed form in the two
  activations (:func:`_uniform_centroid`): the exact envelope's integral summed in another
  order, equal to ``MODE_EXACT`` up to rounding (a few ulp).
* **Exact envelope** (``MODE_EXACT``): max aggregation and piecewise-linear terms. Rules sharing
  an output term are merged first: ``max_r min(alpha_r, mu_T) = min(max_r alpha_r, mu_T)`` and
  ``max_r alpha_r mu_T = (max_r alpha_r) mu_T``. The range is cut at the term vertices (sorted
  at compile time), the clip points and the pairwise crossings of the clipped lines, and ``mu``
  and ``y mu`` are integrated exactly on every linear piece; centroid, bisector and the maxima
  (mom, som, lom) are exact up to rounding.
* **Adaptive quadrature** (``MODE_QUAD``): everything else (smooth terms, sum or probabilistic-or
  aggregation). The range is cut at every term's knots, and each piece is integrated by adaptive
  Gauss-Kronrod (7, 15) until the estimated error of the centroid is below 1e-10 of the range;
  piecewise-linear integrands (sum aggregation of linear terms) are integrated exactly.
* **Sugeno** (``MODE_SUGENO``): weighted average or weighted sum of the rules' constant or linear
  output levels.

Flat encoding
-------------
``fis_i`` (int64) starts with a header (``H_*`` slots, filled by :func:`encode_header`), then:

* input ``v``: ints ``IN_*`` at ``fis_i[off_in + IN_STRIDE v]``; floats ``INF_*`` at
  ``fis_f[f_off_in + INF_STRIDE v]``.
* output ``o``: ints ``OUT_*`` at ``fis_i[off_out + OUT_STRIDE o]``; floats ``OUTF_*`` at
  ``fis_f[f_off_out + OUTF_STRIDE o]``. For ``MODE_EXACT``, ``fis_f[f_static : + n_static]``
  are the sorted range ends and term vertices inside the range, and ``fis_i[i_cover + k]`` ..
  ``fis_i[i_cover + k + 1]`` delimit the list (in ``fis_i``) of the global indices of the terms
  that are non-zero on static interval ``k``; entry ``j`` of that list (counted over all
  intervals) is the term there as a line, ``fis_f[f_lines + 3 j : + 3]`` = (value at the
  interval's start, slope, 1 / slope or 0 for a flat line). For ``MODE_QUAD`` the static list
  holds the range ends and every term knot inside the range.
* term ``g`` (numbered globally, inputs' terms first, then outputs' terms, then the complements
  that negated conclusions use): ``TI_*`` at ``fis_i[off_terms + TI_STRIDE g]``; its parameters
  start at ``fis_f[fis_i[... + TI_F_PARAMS]]`` (4 for membership functions, 1 for a Sugeno
  constant, ``n_in + 1`` for a Sugeno linear term).
* rule ``r`` (stride ``1 + n_in + n_out``): connective (``CONN_AND`` / ``CONN_OR``), then per
  input the global term index + 1 (0: input not used, negative: ``not``), then per output the
  global term index + 1 (0: output not set); weight ``fis_f[f_off_rules + r]``. Rules are
  grouped by the terms (t0, t1) they require of inputs 0 and 1: group ``c`` spans rules
  ``fis_i[off_groups + 2 c]`` .. ``fis_i[off_groups + 2 c + 1]``.

The scratch array ``work`` holds: one slot per global term (memberships of input terms,
aggregated activations of output terms), the clamped inputs (``w_x``), the Sugeno sums
(``w_sums``), per-rule strengths (``w_rules``, only for aggregations that cannot merge rules),
the breakpoints, lines and pieces of the exact path, and the quadrature stack and leaves.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

# --- header of fis_i: the slot of every field (filled by name with encode_header) ------------
MAGIC = 0x46534D44  # "FSMD"
H_MAGIC = 0
H_N_IN = 1
H_N_OUT = 2
H_N_RULES = 3
H_N_TERMS = 4
H_FIS_TYPE = 5
H_AND_METHOD = 6
H_OR_METHOD = 7
H_IMPLICATION = 8
H_AGGREGATION = 9
H_DEFUZZ = 10
H_PER_RULE = 11
H_FAST_INPUTS = 12
H_NORMALIZE = 13
H_RESOLUTION = 14
H_OFF_IN = 15
H_OFF_OUT = 16
H_OFF_TERMS = 17
H_OFF_RULES = 18
H_OFF_GROUPS = 19
H_F_OFF_IN = 20
H_F_OFF_OUT = 21
H_F_OFF_RULES = 22
H_W_X = 23
H_W_SUMS = 24
H_W_RULES = 25
H_W_BREAKS = 26
H_W_LINES = 27
H_W_PIECES = 28
H_W_STACK = 29
H_W_LEAVES = 30
H_MAX_LEAVES = 31
H_WORK_SIZE = 32
H_ALL_FAST = 33
H_W_BPTS = 34
H_MAX_BPTS = 35
H_MATLAB = 36     # 1: MATLAB's evalfis arithmetic (grid outputs, its no-rule and Sugeno sums)
H_SAMPLES = 37    # MATLAB's NumSamplePoints of the output grid (MODE_GRID)
H_LEVEL_DEFUZZ = 38  # DEFUZZ_WTAVER / DEFUZZ_WTSUM of the Sugeno and Tsukamoto outputs
H_ACTIVATION = 39    # ACT_*: fuzzylite's activation method (which rules are triggered)
H_ACT_RULES = 40     # its number of rules (first, last, highest, lowest)
H_ACT_CMP = 41       # its comparison (threshold): CMP_*
H_F_ACT = 42         # fis_f offset of its threshold
H_OFF_ORDER = 43     # fis_i offset: written rule index of each compiled rule, then the inverse
HEADER_SIZE = 44

HEADER_FIELDS: dict[str, int] = {
    name[2:].lower(): value for name, value in dict(globals()).items()
    if name.startswith("H_") and isinstance(value, int)
}

# --- input record: ints, then floats ---------------------------------------------------------
IN_N_TERMS = 0
IN_FIRST = 1      # global index of the first term
IN_F_PEAKS = 2    # fast cells: fis_f offset of the sorted peaks
IN_STRIDE = 3
INF_LO = 0
INF_HI = 1
INF_P0 = 2        # fast cells: first peak and 1 / spacing
INF_INV_STEP = 3
INF_STRIDE = 4

# --- output record: ints, then floats --------------------------------------------------------
OUT_N_TERMS = 0   # including the complements used by negated conclusions
OUT_FIRST = 1
OUT_MODE = 2
OUT_N_STATIC = 3
OUT_F_STATIC = 4
OUT_I_COVER = 5
OUT_F_LINES = 6
OUT_STRIDE = 7
OUTF_LO = 0
OUTF_HI = 1
OUTF_DEFAULT = 2
OUTF_STRIDE = 3

MODE_EXACT, MODE_FAST, MODE_QUAD, MODE_SUGENO, MODE_GRID, MODE_TSUKAMOTO = 0, 1, 2, 3, 4, 5

# --- term record -------------------------------------------------------------------------------
TI_TYPE = 0
TI_F_PARAMS = 1
TI_STRIDE = 2

# --- method codes ----------------------------------------------------------------------------
TYPE_MAMDANI, TYPE_SUGENO, TYPE_TSUKAMOTO, TYPE_HYBRID = 0, 1, 2, 3
# t-norms (conjunction, implication) and s-norms (disjunction; aggregation = AGG_* below):
# fuzzylite's operators; the first two of each are MATLAB's.
T_MIN, T_PROD, T_BOUNDED_DIFFERENCE, T_DRASTIC, T_EINSTEIN, T_HAMACHER, T_NILPOTENT = range(7)
(S_MAX, S_PROBOR, S_BOUNDED_SUM, S_DRASTIC, S_EINSTEIN, S_HAMACHER, S_NILPOTENT, S_NORMALIZED,
 S_SUM) = range(9)
AND_MIN, AND_PROD = T_MIN, T_PROD
OR_MAX, OR_PROBOR = S_MAX, S_PROBOR
IMP_MIN, IMP_PROD = T_MIN, T_PROD
AGG_MAX, AGG_SUM, AGG_PROBOR = 0, 1, 2
# Further aggregations: AGG code = S code + 1 (S_BOUNDED_SUM .. S_NORMALIZED -> 3 .. 8).
AGG_BOUNDED_SUM, AGG_DRASTIC, AGG_EINSTEIN, AGG_HAMACHER, AGG_NILPOTENT, AGG_NORMALIZED = range(
    3, 9)
DEFUZZ_CENTROID, DEFUZZ_BISECTOR, DEFUZZ_MOM, DEFUZZ_SOM, DEFUZZ_LOM = 0, 1, 2, 3, 4
DEFUZZ_WTAVER, DEFUZZ_WTSUM = 5, 6
CONN_AND, CONN_OR = 0, 1
# fuzzylite's activation methods; ACT_GENERAL (every rule) is MATLAB's.
ACT_GENERAL, ACT_FIRST, ACT_LAST, ACT_HIGHEST, ACT_LOWEST, ACT_PROPORTIONAL, ACT_THRESHOLD = (
    range(7))
ACTIVATION_CODES = {"general": ACT_GENERAL, "first": ACT_FIRST, "last": ACT_LAST,
                    "highest": ACT_HIGHEST, "lowest": ACT_LOWEST,
                    "proportional": ACT_PROPORTIONAL, "threshold": ACT_THRESHOLD}
CMP_LT, CMP_LE, CMP_EQ, CMP_NE, CMP_GE, CMP_GT = range(6)
COMPARISON_CODES = {"<": CMP_LT, "<=": CMP_LE, "==": CMP_EQ, "!=": CMP_NE, ">=": CMP_GE,
                    ">": CMP_GT}

TYPE_CODES = {"mamdani": TYPE_MAMDANI, "sugeno": TYPE_SUGENO, "tsukamoto": TYPE_TSUKAMOTO,
              "hybrid": TYPE_HYBRID}
TNORM_CODES = {"min": T_MIN, "prod": T_PROD, "bounded_difference": T_BOUNDED_DIFFERENCE,
               "drastic_product": T_DRASTIC, "einstein_product": T_EINSTEIN,
               "hamacher_product": T_HAMACHER, "nilpotent_minimum": T_NILPOTENT}
AND_CODES = TNORM_CODES
OR_CODES = {"max": S_MAX, "probor": S_PROBOR, "bounded_sum": S_BOUNDED_SUM,
            "drastic_sum": S_DRASTIC, "einstein_sum": S_EINSTEIN, "hamacher_sum": S_HAMACHER,
            "nilpotent_maximum": S_NILPOTENT, "normalized_sum": S_NORMALIZED, "sum": S_SUM}
IMPLICATION_CODES = TNORM_CODES
AGGREGATION_CODES = {"max": AGG_MAX, "sum": AGG_SUM, "probor": AGG_PROBOR,
                     "bounded_sum": AGG_BOUNDED_SUM, "drastic_sum": AGG_DRASTIC,
                     "einstein_sum": AGG_EINSTEIN, "hamacher_sum": AGG_HAMACHER,
                     "nilpotent_maximum": AGG_NILPOTENT, "normalized_sum": AGG_NORMALIZED}
DEFUZZ_CODES = {"centroid": DEFUZZ_CENTROID, "bisector": DEFUZZ_BISECTOR, "mom": DEFUZZ_MOM,
                "som": DEFUZZ_SOM, "lom": DEFUZZ_LOM, "wtaver": DEFUZZ_WTAVER,
                "wtsum": DEFUZZ_WTSUM}

# --- term types (parameters in MATLAB's order unless noted) ------------------------------------
TERM_TRAPEZOID = 0  # (a, b, c, d), a <= b <= c <= d; a triangle has b == c
TERM_LEFT = 1       # (a, b): 1 for x <= a, linear down to 0 at b
TERM_RIGHT = 2      # (a, b): 0 for x <= a, linear up to 1 at b
TERM_GAUSS = 3      # (mean, sigma) -- fuzzysmc's order; MATLAB's gaussmf is [sigma mean]
TERM_GAUSS2 = 4     # gauss2mf (sigma1, c1, sigma2, c2)
TERM_BELL = 5       # gbellmf (a, b, c)
TERM_SIGMOID = 6    # sigmf (a, c)
TERM_DSIGMOID = 7   # dsigmf (a1, c1, a2, c2): |sigmf(a1, c1) - sigmf(a2, c2)|
TERM_PSIGMOID = 8   # psigmf (a1, c1, a2, c2): sigmf(a1, c1) sigmf(a2, c2)
TERM_PI = 9         # pimf (a, b, c, d): smf(a, b) zmf(c, d)
TERM_S = 10         # smf (a, b)
TERM_Z = 11         # zmf (a, b)
TERM_LINS = 12      # linsmf (a, b)
TERM_LINZ = 13      # linzmf (a, b)
TERM_CONSTANT = 14  # Sugeno constant (c,)
TERM_LINEAR = 15    # Sugeno linear (p1 .. pn, c)
# fuzzylite's terms (parameters in fuzzylite's order)
TERM_BINARY = 16    # (start, direction): 1 from start towards direction, else 0
TERM_SPIKE = 17     # (center, width): exp(-|10 (x - center) / width|)
TERM_COSINE = 18    # (center, width): (1 + cos(2 pi (x - center) / width)) / 2 within width
TERM_CONCAVE = 19   # (inflection, end)
TERM_SEMIELLIPSE = 20  # (start, end)
TERM_ARC = 21       # (start, end): a quarter circle from 0 at start to 1 at end
TERM_DISCRETE = 22  # (n, x1, y1, ..., xn, yn): linear interpolation, constant outside
TERM_NOT = 32       # added to a type: the complement 1 - mu (negated conclusions)

PIECEWISE_LINEAR_TYPES = (TERM_TRAPEZOID, TERM_LEFT, TERM_RIGHT, TERM_LINS, TERM_LINZ,
                          TERM_BINARY, TERM_DISCRETE)
#: Monotonic terms with an inverse: the output terms a Tsukamoto system may use.
TSUKAMOTO_TYPES = (TERM_LEFT, TERM_RIGHT, TERM_LINS, TERM_LINZ, TERM_SIGMOID, TERM_S, TERM_Z,
                   TERM_CONCAVE, TERM_ARC)

# Relative tolerance used to recognise the maximum plateau in mom / som / lom.
_MOM_RTOL = 1e-12
# Adaptive quadrature: relative error target of area and moment, depth and leaf limits.
QUAD_RTOL = 1e-11
QUAD_MAX_DEPTH = 48
QUAD_MAX_LEAVES = 4096
# Samples per static interval that locate the kinks of the aggregated set; most kinks kept.
QUAD_SCAN = 32
QUAD_MAX_BPTS = 1024

# Gauss-Kronrod (7, 15) nodes and weights (QUADPACK qk15).
_XGK = np.array([0.991455371120812639206854697526329, 0.949107912342758524526189684047851,
                 0.864864423359769072789712788640926, 0.741531185599394439863864773280788,
                 0.586087235467691130294144845693013, 0.405845151377397166906606412076961,
                 0.207784955007898467600689403773245, 0.0])
_WGK = np.array([0.022935322010529224963732008058970, 0.063092092629978553290700663189204,
                 0.104790010322250183839876322541518, 0.140653259715525918745189590510238,
                 0.169004726639267902826583426598550, 0.190350578064785409913256402421014,
                 0.204432940075298892414161999234649, 0.209482141084727828012999174891714])
_WG = np.array([0.129484966168869693270611432679082, 0.279705391489276667901467771423780,
                0.381830050505118944950369775488975, 0.417959183673469387755102040816327])


def encode_header(ints: np.ndarray, **fields: int) -> None:
    """Write the header of a compiled system into ``ints[:HEADER_SIZE]`` by field name.

    Every field of :data:`HEADER_FIELDS` but ``magic`` must be given (``magic`` is set here);
    an unknown or missing name raises ``KeyError``, so the encoder and the kernel cannot drift.
    """
    fields = {"magic": MAGIC, **fields}
    unknown = set(fields) - set(HEADER_FIELDS)
    missing = set(HEADER_FIELDS) - set(fields)
    if unknown or missing:
        raise KeyError(f"encode_header: unknown {sorted(unknown)}, missing {sorted(missing)}")
    for name, value in fields.items():
        ints[HEADER_FIELDS[name]] = int(value)


# --- membership functions ----------------------------------------------------------------------
@njit(cache=True, nogil=True, error_model="numpy")
def _sigmoid(a, c, x):
    return 1.0 / (1.0 + math.exp(-a * (x - c)))


@njit(cache=True, nogil=True, error_model="numpy")
def _smf(a, b, x):
    if a >= b:
        return 1.0 if x >= 0.5 * (a + b) else 0.0
    if x <= a:
        return 0.0
    if x >= b:
        return 1.0
    if x <= 0.5 * (a + b):
        t = (x - a) / (b - a)
        return 2.0 * t * t
    t = (x - b) / (b - a)
    return 1.0 - 2.0 * t * t


@njit(cache=True, nogil=True, error_model="numpy")
def _zmf(a, b, x):
    if a >= b:
        return 1.0 if x <= 0.5 * (a + b) else 0.0
    if x <= a:
        return 1.0
    if x >= b:
        return 0.0
    if x <= 0.5 * (a + b):
        t = (x - a) / (b - a)
        return 1.0 - 2.0 * t * t
    t = (x - b) / (b - a)
    return 2.0 * t * t


@njit(cache=True, nogil=True, error_model="numpy")
def _base_membership(ttype, a, b, c, d, x):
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
    if ttype == TERM_GAUSS:
        z = (x - a) / b
        return math.exp(-0.5 * z * z)
    if ttype == TERM_GAUSS2:
        f = 1.0
        if x <= b:
            z = (x - b) / a
            f = math.exp(-0.5 * z * z)
        if x >= d:
            z = (x - d) / c
            f *= math.exp(-0.5 * z * z)
        return f
    if ttype == TERM_BELL:
        z = (x - c) / a
        return 1.0 / (1.0 + (z * z) ** b)
    if ttype == TERM_SIGMOID:
        return _sigmoid(a, b, x)
    if ttype == TERM_DSIGMOID:
        return abs(_sigmoid(a, b, x) - _sigmoid(c, d, x))
    if ttype == TERM_PSIGMOID:
        return _sigmoid(a, b, x) * _sigmoid(c, d, x)
    if ttype == TERM_PI:
        return _smf(a, b, x) * _zmf(c, d, x)
    if ttype == TERM_S:
        return _smf(a, b, x)
    if ttype == TERM_Z:
        return _zmf(a, b, x)
    if ttype == TERM_LINS:
        if x < a:
            return 0.0
        if x >= b:
            return 1.0
        return (x - a) / (b - a)
    if ttype == TERM_LINZ:
        if x < a:
            return 1.0
        if x >= b:
            return 0.0
        return (b - x) / (b - a)
    if ttype == TERM_BINARY:
        if (b > a and x >= a) or (b < a and x <= a):
            return 1.0
        return 0.0
    if ttype == TERM_SPIKE:
        return math.exp(-abs(10.0 / b * (x - a)))
    if ttype == TERM_COSINE:
        if x < a - 0.5 * b or x > a + 0.5 * b:
            return 0.0
        return 0.5 * (1.0 + math.cos(2.0 / b * math.pi * (x - a)))
    if ttype == TERM_CONCAVE:
        if a <= b and x < b:
            return (b - a) / (2.0 * b - a - x)
        if a >= b and x > b:
            return (a - b) / (a - 2.0 * b + x)
        return 1.0
    if ttype == TERM_SEMIELLIPSE:
        if x < a or x > b:
            return 0.0
        r = 0.5 * (b - a)
        z = x - (a + r)
        return math.sqrt(max(r * r - z * z, 0.0)) / r
    if ttype == TERM_ARC:
        r = b - a
        if (a < b and a <= x <= b) or (a > b and b <= x <= a):
            z = x - b
            return math.sqrt(max(r * r - z * z, 0.0)) / abs(r)
        if (a < b and x > b) or (a > b and x < b):
            return 1.0
        return 0.0
    return np.nan


@njit(cache=True, nogil=True, error_model="numpy")
def tsukamoto_level(ttype, a, b, w):
    """The crisp value ``z`` where a monotonic term (``TSUKAMOTO_TYPES``, parameters as
    :func:`membership`) reaches the degree ``w`` (fuzzylite's ``Term.tsukamoto``)."""
    if ttype == TERM_RIGHT or ttype == TERM_LINS:
        return a + (b - a) * w
    if ttype == TERM_LEFT or ttype == TERM_LINZ:
        return b + (a - b) * w
    if ttype == TERM_SIGMOID:
        return b + math.log(1.0 / w - 1.0) / -a
    if ttype == TERM_S:
        if w <= 0.5:
            return a + (b - a) * math.sqrt(w / 2.0)
        return b - (b - a) * math.sqrt((1.0 - w) / 2.0)
    if ttype == TERM_Z:
        if w <= 0.5:
            return b - (b - a) * math.sqrt(w / 2.0)
        return a + (b - a) * math.sqrt((1.0 - w) / 2.0)
    if ttype == TERM_CONCAVE:
        return (a - b) / w + 2.0 * b - a
    if ttype == TERM_ARC:
        r = b - a
        sign = -1.0 if a < b else 1.0
        return b + sign * math.sqrt(max(r * r - (w * r) * (w * r), 0.0))
    return np.nan


@njit(cache=True, nogil=True, inline="always")
def _tnorm(code, a, b):
    """t-norm ``code`` (``T_*``) of ``a`` and ``b`` (fuzzylite's formulas)."""
    if code == T_MIN:
        return min(a, b)
    if code == T_PROD:
        return a * b
    if code == T_BOUNDED_DIFFERENCE:
        return max(0.0, a + b - 1.0)
    if code == T_DRASTIC:
        return min(a, b) if max(a, b) == 1.0 else 0.0
    if code == T_EINSTEIN:
        return (a * b) / (2.0 - (a + b - a * b))
    if code == T_HAMACHER:
        return (a * b) / (a + b - a * b) if a + b != 0.0 else 0.0
    return min(a, b) if a + b > 1.0 else 0.0  # T_NILPOTENT


@njit(cache=True, nogil=True, inline="always")
def _snorm(code, a, b):
    """s-norm ``code`` (``S_*``) of ``a`` and ``b`` (fuzzylite's formulas)."""
    if code == S_MAX:
        return max(a, b)
    if code == S_PROBOR:
        return a + b - a * b
    if code == S_BOUNDED_SUM:
        return min(1.0, a + b)
    if code == S_DRASTIC:
        return max(a, b) if min(a, b) == 0.0 else 1.0
    if code == S_EINSTEIN:
        return (a + b) / (1.0 + a * b)
    if code == S_HAMACHER:
        return (a + b - 2.0 * a * b) / (1.0 - a * b) if a * b != 1.0 else 1.0
    if code == S_NILPOTENT:
        return max(a, b) if a + b < 1.0 else 1.0
    if code == S_NORMALIZED:
        return (a + b) / max(1.0, a + b)
    return a + b  # S_SUM


@njit(cache=True, nogil=True, inline="always")
def _aggregate(agg, m, v):
    """Aggregation ``agg`` (``AGG_*``) of the running value ``m`` and one implied value."""
    if agg == AGG_MAX:
        return v if v > m else m
    if agg == AGG_SUM:
        return m + v
    if agg == AGG_PROBOR:
        return m + v - m * v
    return _snorm(agg - 1, m, v)


@njit(cache=True, nogil=True, inline="always")
def _implication(imp, mu, alpha):
    """Implication ``imp`` (a ``T_*`` code) of a membership and a firing strength."""
    if imp == T_MIN:
        return min(mu, alpha)
    if imp == T_PROD:
        return mu * alpha
    return _tnorm(imp, mu, alpha)


@njit(cache=True, nogil=True, error_model="numpy")
def membership(ttype, a, b, c, d, x):
    """Membership degree in [0, 1] of crisp ``x`` in a term of type ``ttype`` (a ``TERM_*``
    code, plus ``TERM_NOT`` for the complement) with encoded parameters ``(a, b, c, d)``."""
    if ttype >= TERM_NOT:
        return 1.0 - _base_membership(ttype - TERM_NOT, a, b, c, d, x)
    return _base_membership(ttype, a, b, c, d, x)


@njit(cache=True, error_model="numpy")
def membership_slope(ttype, a, b, c, d, x):
    """d mu / dx of a piecewise-linear term at a point that is not one of its vertices."""
    sign = 1.0
    if ttype >= TERM_NOT:
        sign = -1.0
        ttype -= TERM_NOT
    if ttype == TERM_TRAPEZOID:
        if x < a or x > d:
            return 0.0
        if x < b:
            return sign / (b - a)
        if x <= c:
            return 0.0
        return -sign / (d - c)
    if ttype == TERM_BINARY:
        return 0.0
    if x <= a or x >= b:
        return 0.0
    if ttype == TERM_LEFT or ttype == TERM_LINZ:
        return -sign / (b - a)
    return sign / (b - a)


@njit(cache=True, error_model="numpy")
def membership_array(ttype, params, xs, out):
    """:func:`membership` of every ``xs[i]`` into ``out[i]`` (for plots and the Python API)."""
    a = params[0]
    b = params[1]
    c = params[2]
    d = params[3]
    for i in range(xs.shape[0]):
        out[i] = membership(ttype, a, b, c, d, xs[i])


# --- helpers of the general path (scalar results; the fast path calls none of them) -----------
@njit(cache=True, nogil=True, error_model="numpy")
def discrete_membership(fis_f, p, x):
    """fuzzylite's ``Discrete`` term stored at ``fis_f[p:]`` as ``n, x1, y1, ..., xn, yn``
    (increasing x): linear interpolation, the end values outside (``numpy.interp``)."""
    n = int(fis_f[p])
    if x != x:
        return np.nan
    if x <= fis_f[p + 1]:
        return fis_f[p + 2]
    if x >= fis_f[p + 2 * n - 1]:
        return fis_f[p + 2 * n]
    lo = 0
    hi = n - 1
    while hi - lo > 1:  # bisection: x in [x_lo, x_hi)
        mid = (lo + hi) // 2
        if fis_f[p + 1 + 2 * mid] <= x:
            lo = mid
        else:
            hi = mid
    x0 = fis_f[p + 1 + 2 * lo]
    y0 = fis_f[p + 2 + 2 * lo]
    x1 = fis_f[p + 1 + 2 * hi]
    y1 = fis_f[p + 2 + 2 * hi]
    return y0 + (y1 - y0) * (x - x0) / (x1 - x0)


@njit(cache=True, nogil=True, error_model="numpy")
def discrete_slope(fis_f, p, x):
    """d mu / dx of a ``Discrete`` term (as :func:`discrete_membership`) at a point that is not
    one of its x values."""
    n = int(fis_f[p])
    for i in range(n - 1):
        x0 = fis_f[p + 1 + 2 * i]
        x1 = fis_f[p + 3 + 2 * i]
        if x0 < x < x1:
            return (fis_f[p + 4 + 2 * i] - fis_f[p + 2 + 2 * i]) / (x1 - x0)
    return 0.0


@njit(cache=True, error_model="numpy")
def discrete_array(params, xs, out):
    """:func:`discrete_membership` of every ``xs[i]`` into ``out[i]``; ``params`` as stored."""
    for i in range(xs.shape[0]):
        out[i] = discrete_membership(params, 0, xs[i])


@njit(cache=True, nogil=True, inline="always")
def _term_mu(fis_i, fis_f, g, y):
    t = fis_i[H_OFF_TERMS] + TI_STRIDE * g
    p = fis_i[t + TI_F_PARAMS]
    ttype = fis_i[t + TI_TYPE]
    if ttype == TERM_DISCRETE:
        return discrete_membership(fis_f, p, y)
    if ttype == TERM_DISCRETE + TERM_NOT:
        return 1.0 - discrete_membership(fis_f, p, y)
    return membership(ttype, fis_f[p], fis_f[p + 1], fis_f[p + 2], fis_f[p + 3], y)


@njit(cache=True, nogil=True, error_model="numpy")
def _aggregated(fis_i, fis_f, work, o, y):
    """The aggregated output set of output ``o`` at ``y`` (general path)."""
    imp = fis_i[H_IMPLICATION]
    agg = fis_i[H_AGGREGATION]
    m = 0.0
    if fis_i[H_PER_RULE] == 1:
        n_in = fis_i[H_N_IN]
        stride = 1 + n_in + fis_i[H_N_OUT]
        off_r = fis_i[H_OFF_RULES]
        w_rules = fis_i[H_W_RULES]
        for r in range(fis_i[H_N_RULES]):
            alpha = work[w_rules + r]
            if alpha <= 0.0:
                continue
            code = fis_i[off_r + r * stride + 1 + n_in + o]
            if code <= 0:
                continue
            mu = _term_mu(fis_i, fis_f, code - 1, y)
            m = _aggregate(agg, m, _implication(imp, mu, alpha))
        return m
    base_o = fis_i[H_OFF_OUT] + OUT_STRIDE * o
    first = fis_i[base_o + OUT_FIRST]
    for g in range(first, first + fis_i[base_o + OUT_N_TERMS]):
        alpha = work[g]
        if alpha <= 0.0:
            continue
        mu = _term_mu(fis_i, fis_f, g, y)
        v = _implication(imp, mu, alpha)
        if agg == AGG_SUM:
            m += v  # sum aggregation with product implication: alpha holds the rules' sum
        elif v > m:
            m = v
    return m


@njit(cache=True, nogil=True, error_model="numpy")
def _gk15(fis_i, fis_f, work, o, a, b, mid):
    """Kronrod and Gauss estimates of the integrals of mu and (y - mid) mu over [a, b]."""
    centre = 0.5 * (a + b)
    half = 0.5 * (b - a)
    fc = _aggregated(fis_i, fis_f, work, o, centre)
    ka = _WGK[7] * fc
    ga = _WG[3] * fc
    km = _WGK[7] * fc * (centre - mid)
    gm = _WG[3] * fc * (centre - mid)
    for j in range(7):
        dx = half * _XGK[j]
        y1 = centre - dx
        y2 = centre + dx
        f1 = _aggregated(fis_i, fis_f, work, o, y1)
        f2 = _aggregated(fis_i, fis_f, work, o, y2)
        ka += _WGK[j] * (f1 + f2)
        km += _WGK[j] * (f1 * (y1 - mid) + f2 * (y2 - mid))
        if j % 2 == 1:
            ga += _WG[j // 2] * (f1 + f2)
            gm += _WG[j // 2] * (f1 * (y1 - mid) + f2 * (y2 - mid))
    return half * ka, half * ga, half * km, half * gm


@njit(cache=True, nogil=True, error_model="numpy")
def _implied(fis_i, fis_f, g, alpha, clip, y):
    # ``clip`` (min implication) is the common case; other t-norms from the header.
    mu = _term_mu(fis_i, fis_f, g, y)
    if clip:
        return min(mu, alpha)
    return _implication(fis_i[H_IMPLICATION], mu, alpha)


@njit(cache=True, nogil=True, error_model="numpy")
def _phi(fis_i, fis_f, g1, a1, g2, a2, clip, y):
    """``mu_g1(y) - a1`` when ``g2 < 0``, else implied term (g1, a1) minus implied (g2, a2)."""
    if g2 < 0:
        return _term_mu(fis_i, fis_f, g1, y) - a1
    return _implied(fis_i, fis_f, g1, a1, clip, y) - _implied(fis_i, fis_f, g2, a2, clip, y)


@njit(cache=True, nogil=True, error_model="numpy")
def _sign_changes(fis_i, fis_f, g1, a1, g2, a2, clip, lo, hi, work, wbp, nb, max_b):
    """Append to ``work[wbp + nb:]`` the points of (lo, hi) where ``phi`` changes sign, found on
    ``QUAD_SCAN`` samples and refined by bisection: ``phi = mu_g1 - a1`` (a clip point) when
    ``g2 < 0``, else the difference of the implied terms (g1, a1) and (g2, a2). Returns the new
    count."""
    step = (hi - lo) / QUAD_SCAN
    prev_y = lo
    prev = 0.0
    for i in range(QUAD_SCAN + 1):
        y = lo + i * step if i < QUAD_SCAN else hi
        cur = _phi(fis_i, fis_f, g1, a1, g2, a2, clip, y)
        if i > 0 and ((prev < 0.0 < cur) or (cur < 0.0 < prev)) and nb < max_b:
            left = prev_y
            right = y
            for _ in range(60):
                m = 0.5 * (left + right)
                if (_phi(fis_i, fis_f, g1, a1, g2, a2, clip, m) < 0.0) == (prev < 0.0):
                    left = m
                else:
                    right = m
            work[wbp + nb] = 0.5 * (left + right)
            nb += 1
        if cur != 0.0:
            prev = cur
            prev_y = y
    return nb


@njit(cache=True, nogil=True, error_model="numpy")
def _quad_breakpoints(fis_i, fis_f, work, o):
    """The pieces the quadrature of output ``o`` starts from, sorted in ``work[w_bpts:]``: the
    static knots and, inside each static interval, the kinks of the aggregated set (the clip
    points of every active term or rule with min implication and, with max aggregation, the
    crossings of two active implied terms). An adaptive rule can miss a kink next to the end of
    an interval (its halves then agree); cutting there makes every piece smooth. Returns the
    number of points."""
    base_o = fis_i[H_OFF_OUT] + OUT_STRIDE * o
    n_static = fis_i[base_o + OUT_N_STATIC]
    f_static = fis_i[base_o + OUT_F_STATIC]
    first = fis_i[base_o + OUT_FIRST]
    nt = fis_i[base_o + OUT_N_TERMS]
    clip = fis_i[H_IMPLICATION] == IMP_MIN
    per_rule = fis_i[H_PER_RULE] == 1
    wbp = fis_i[H_W_BPTS]
    max_b = fis_i[H_MAX_BPTS] - 1
    n_in = fis_i[H_N_IN]
    stride = 1 + n_in + fis_i[H_N_OUT]
    off_r = fis_i[H_OFF_RULES]
    w_rules = fis_i[H_W_RULES]
    nb = 0
    for k in range(n_static - 1):
        lo = fis_f[f_static + k]
        hi = fis_f[f_static + k + 1]
        if nb < max_b:
            work[wbp + nb] = lo
            nb += 1
        if not hi > lo:
            continue
        start = nb
        if per_rule:
            if clip:
                for r in range(fis_i[H_N_RULES]):
                    alpha = work[w_rules + r]
                    code = fis_i[off_r + r * stride + 1 + n_in + o]
                    if alpha > 0.0 and code > 0:
                        nb = _sign_changes(fis_i, fis_f, code - 1, alpha, -1, 0.0, clip, lo, hi,
                                           work, wbp, nb, max_b)
        else:
            for g in range(first, first + nt):
                alpha = work[g]
                if not alpha > 0.0:
                    continue
                if clip:
                    nb = _sign_changes(fis_i, fis_f, g, alpha, -1, 0.0, clip, lo, hi, work,
                                       wbp, nb, max_b)
                if fis_i[H_AGGREGATION] == AGG_MAX:
                    for g2 in range(g + 1, first + nt):
                        if work[g2] > 0.0:
                            nb = _sign_changes(fis_i, fis_f, g, alpha, g2, work[g2], clip, lo,
                                               hi, work, wbp, nb, max_b)
        # Sort this interval's kinks (few: insertion sort).
        for i in range(start + 1, nb):
            v = work[wbp + i]
            j = i - 1
            while j >= start and work[wbp + j] > v:
                work[wbp + j + 1] = work[wbp + j]
                j -= 1
            work[wbp + j + 1] = v
    work[wbp + nb] = fis_f[f_static + n_static - 1]
    return nb + 1


@njit(cache=True, nogil=True, error_model="numpy")
def _quad_output(fis_i, fis_f, work, o, method):
    """Defuzzify output ``o`` by adaptive quadrature (``MODE_QUAD``)."""
    fo = fis_i[H_F_OFF_OUT] + OUTF_STRIDE * o
    lo = fis_f[fo + OUTF_LO]
    hi = fis_f[fo + OUTF_HI]
    width = hi - lo
    mid = 0.5 * (lo + hi)
    if method == DEFUZZ_MOM or method == DEFUZZ_SOM or method == DEFUZZ_LOM:
        return _quad_maxima(fis_i, fis_f, work, o, method, lo, hi)
    # The pieces (knots and kinks) are in work[w_bpts:].
    n_static = _quad_breakpoints(fis_i, fis_f, work, o)
    f_static = fis_i[H_W_BPTS]
    # A first estimate of the area sets the absolute tolerances.
    area0 = 0.0
    for k in range(n_static - 1):
        ka, _, _, _ = _gk15(fis_i, fis_f, work, o, work[f_static + k], work[f_static + k + 1],
                            mid)
        area0 += abs(ka)
    if not area0 > 0.0:
        area0 = 1e-300
    tol_area = QUAD_RTOL * area0 / width
    tol_moment = QUAD_RTOL * area0
    ws = fis_i[H_W_STACK]
    wleaf = fis_i[H_W_LEAVES]
    store = method == DEFUZZ_BISECTOR
    max_leaves = fis_i[H_MAX_LEAVES]
    n_leaves = 0
    area = 0.0
    moment = 0.0
    for k in range(n_static - 1):
        # Depth-first, left half first: leaves are accepted in increasing y. Each stack entry is
        # an interval with its Kronrod estimates; it is accepted when the estimates of its two
        # halves add up to it (more robust at kinks than the Kronrod - Gauss difference alone)
        # and the halves' sum is kept.
        a0 = work[f_static + k]
        b0 = work[f_static + k + 1]
        ka, _, km, _ = _gk15(fis_i, fis_f, work, o, a0, b0, mid)
        work[ws] = a0
        work[ws + 1] = b0
        work[ws + 2] = 0.0
        work[ws + 3] = ka
        work[ws + 4] = km
        top = 1
        while top > 0:
            top -= 1
            q = ws + 5 * top
            a = work[q]
            b = work[q + 1]
            depth = work[q + 2]
            ka = work[q + 3]
            km = work[q + 4]
            m = 0.5 * (a + b)
            la, _, lm, _ = _gk15(fis_i, fis_f, work, o, a, m, mid)
            ra, _, rm, _ = _gk15(fis_i, fis_f, work, o, m, b, mid)
            h = b - a
            converged = (abs(ka - la - ra) <= tol_area * h and abs(km - lm - rm) <= tol_moment * h)
            if (converged or depth >= QUAD_MAX_DEPTH or n_leaves >= max_leaves - 2
                    or h <= 1e-15 * width):
                area += la + ra
                moment += lm + rm
                if store:
                    q = wleaf + 3 * n_leaves
                    work[q] = a
                    work[q + 1] = m
                    work[q + 2] = la
                    work[q + 3] = m
                    work[q + 4] = b
                    work[q + 5] = ra
                n_leaves += 2
                continue
            work[q] = m
            work[q + 1] = b
            work[q + 2] = depth + 1.0
            work[q + 3] = ra
            work[q + 4] = rm
            work[q + 5] = a
            work[q + 6] = m
            work[q + 7] = depth + 1.0
            work[q + 8] = la
            work[q + 9] = lm
            top += 2
    if not area > 0.0:
        return fis_f[fo + OUTF_DEFAULT]
    if method == DEFUZZ_CENTROID:
        return mid + moment / area
    # Bisector: the middle of the points where the running area reaches half -/+ a tolerance
    # (the middle of a zero-membership gap when the half is reached on one).
    half = 0.5 * area
    tol = 1e-12 * area
    result = 0.0
    for side in range(2):
        target = half - tol if side == 0 else half + tol
        acc = 0.0
        i = 0
        while i < n_leaves - 1:
            part = work[wleaf + 3 * i + 2]
            if (side == 0 and acc + part >= target) or (side == 1 and acc + part > target):
                break
            acc += part
            i += 1
        a = work[wleaf + 3 * i]
        b = work[wleaf + 3 * i + 1]
        left = a
        right = b
        for _ in range(60):
            y = 0.5 * (left + right)
            part, _, _, _ = _gk15(fis_i, fis_f, work, o, a, y, mid)
            below = acc + part < target if side == 0 else acc + part <= target
            if below:
                left = y
            else:
                right = y
        result += 0.5 * (0.5 * (left + right))
    return result


@njit(cache=True, nogil=True, error_model="numpy")
def _quad_maxima(fis_i, fis_f, work, o, method, lo, hi):
    """Mean, smallest or largest of the maxima of a smooth aggregated set: a grid of
    ``resolution`` samples locates them, bisection refines plateau ends and golden-section
    search an isolated peak."""
    n = fis_i[H_RESOLUTION]
    step = (hi - lo) / (n - 1)
    best = 0
    top = -1.0
    for i in range(n):
        y = lo + i * step if i < n - 1 else hi
        m = _aggregated(fis_i, fis_f, work, o, y)
        if m > top:
            top = m
            best = i
    # Golden-section search around the best sample (a peak between grid points).
    a = max(lo, lo + (best - 1) * step)
    b = min(hi, lo + (best + 1) * step)
    g = 0.5 * (math.sqrt(5.0) - 1.0)
    c = b - g * (b - a)
    d = a + g * (b - a)
    fc = _aggregated(fis_i, fis_f, work, o, c)
    fd = _aggregated(fis_i, fis_f, work, o, d)
    for _ in range(80):
        if fc >= fd:
            b = d
            d = c
            fd = fc
            c = b - g * (b - a)
            fc = _aggregated(fis_i, fis_f, work, o, c)
        else:
            a = c
            c = d
            fc = fd
            d = a + g * (b - a)
            fd = _aggregated(fis_i, fis_f, work, o, d)
    y_peak = 0.5 * (a + b)
    f_peak = _aggregated(fis_i, fis_f, work, o, y_peak)
    if f_peak > top:
        top = f_peak
    level = top - _MOM_RTOL * top
    length = 0.0
    first_moment = 0.0
    smallest = np.inf
    largest = -np.inf
    prev_in = False
    start = lo
    for i in range(n + 1):
        if i < n:
            y = lo + i * step if i < n - 1 else hi
            now_in = _aggregated(fis_i, fis_f, work, o, y) >= level
        else:
            y = hi
            now_in = False
        if now_in and not prev_in:
            start = lo
            if i > 0:
                left = y - step
                right = y
                for _ in range(60):
                    mm = 0.5 * (left + right)
                    if _aggregated(fis_i, fis_f, work, o, mm) >= level:
                        right = mm
                    else:
                        left = mm
                start = right
        elif prev_in and not now_in:
            end = hi
            if i < n:
                left = y - step
                right = y
                for _ in range(60):
                    mm = 0.5 * (left + right)
                    if _aggregated(fis_i, fis_f, work, o, mm) >= level:
                        left = mm
                    else:
                        right = mm
                end = left
            length += end - start
            first_moment += 0.5 * (end * end - start * start)
            smallest = min(smallest, start)
            largest = max(largest, end)
        prev_in = now_in
    if smallest > largest:  # the maximum is narrower than the grid: the refined peak
        return y_peak
    if method == DEFUZZ_SOM:
        return smallest
    if method == DEFUZZ_LOM:
        return largest
    return first_moment / length if length > 0.0 else 0.5 * (smallest + largest)


@njit(cache=True, nogil=True, inline="always")
def _clip_points(x0, x1, n_lines, v0a, sa, ca, ia, v0b, sb, cb, ib, clip):
    """The (at most two) clip points inside (x0, x1) of one or two lines (value at x0, slope,
    clip level, inverse slope), sorted; x1 where there is none. Clip points only with min
    implication (a scaled line has no plateau)."""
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
    return p1, p2


@njit(cache=True, nogil=True, inline="always")
def _envelope_piece(a, b, x0, n_lines, v0a, sa, ca, v0b, sb, cb):
    """The upper envelope of one or two clipped lines on [a, b] (no clip point inside): values
    at a, at the crossing xm (b if none) and at b, as (fa, xm, fm, fb)."""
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
    return fa, xm, fm, fb


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _uniform_centroid(fis_i, fis_f, work, base_o, clip):
    """Twice the area and six times the first moment of the aggregated set of a ``MODE_FAST``
    output (a uniform triangular partition spanning exactly its range, max aggregation), in
    closed form.

    Between the neighbouring peaks x0 < x1 (h = x1 - x0, u = (x - x0) / h) only two terms are
    non-zero: the falling F = 1 - u of term k with activation a and the rising R = u of term
    k + 1 with activation b. With g1, g2 the implied sets, the envelope is
    max(g1, g2) = g1 + g2 - min(g1, g2), and all three integrate in closed form over u in [0, 1]:

    * min implication: g1 = min(a, 1 - u), g2 = min(b, u), min(g1, g2) = min(c, u, 1 - u) with
      c = min(a, b, 1/2) (the tent u, 1 - u never exceeds 1/2):
      int g1 = a - a^2 / 2, int u g1 = a / 2 - a^2 / 2 + a^3 / 6, int g2 = b - b^2 / 2,
      int u g2 = b / 2 - b^3 / 6, int min = c - c^2, int u min = (c - c^2) / 2;
    * product implication: g1 = a (1 - u), g2 = b u, min(g1, g2) is the triangle of height
      m = ab / (a + b) over [0, 1] with its apex at u* = a / (a + b):
      int g1 = a / 2, int u g1 = a / 6, int g2 = b / 2, int u g2 = b / 3, int min = m / 2,
      int u min = m (1 + u*) / 6.

    The area on the interval is h int E du, the moment x0 area + h^2 int u E du. Twice and six
    times them are summed (integer multiples of the activations, expanded): nothing cancels or
    underflows for tiny activations. This is the exact envelope of ``MODE_EXACT`` up to rounding
    (tested to 1e-14 of the range) at a fixed handful of operations per interval.
    """
    nt = fis_i[base_o + OUT_N_TERMS]
    first = fis_i[base_o + OUT_FIRST]
    f_breaks = fis_i[base_o + OUT_F_STATIC]
    area2 = 0.0
    moment6 = 0.0
    a = work[first]
    x0 = fis_f[f_breaks]
    for k in range(nt - 1):
        b = work[first + k + 1]
        x1 = fis_f[f_breaks + k + 1]
        if a > 0.0 or b > 0.0:
            if clip:
                c = min(a, b, 0.5)
                area2_u = a * (2.0 - a) + b * (2.0 - b) - 2.0 * c * (1.0 - c)
                moment6_u = a * (3.0 - 3.0 * a + a * a) + b * (3.0 - b * b) - 3.0 * c * (1.0 - c)
            else:
                # Ratios, not 1 / (a + b): that overflows for subnormal activations.
                u_apex = a / (a + b)
                m = b * u_apex
                area2_u = a + b - m
                moment6_u = a + 2.0 * b - m * (1.0 + u_apex)
            h = x1 - x0
            piece2 = h * area2_u
            area2 += piece2
            moment6 += 3.0 * x0 * piece2 + h * h * moment6_u
        a = b
        x0 = x1
    return area2, moment6


@njit(cache=True, nogil=True, inline="always")
def _conclude(fis_i, fis_f, work, base, strength, n_in, n_out, sugeno, sum_merge):
    """Merge one fired rule (record at ``fis_i[base]``, strength times weight) into the output
    activations or the Sugeno sums."""
    off_out = fis_i[H_OFF_OUT]
    off_tt = fis_i[H_OFF_TERMS]
    w_x = fis_i[H_W_X]
    w_sums = fis_i[H_W_SUMS]
    for o in range(n_out):
        code = fis_i[base + 1 + n_in + o]
        if code <= 0:
            continue
        out_mode = MODE_EXACT
        if sugeno:
            out_mode = fis_i[off_out + OUT_STRIDE * o + OUT_MODE]
        if out_mode == MODE_TSUKAMOTO:
            # fuzzylite groups a term's rules (unbounded sum), then inverts it
            work[code - 1] += strength
        elif out_mode == MODE_SUGENO:
            # Level z of the rule: constant, or linear in the clamped inputs.
            tr = off_tt + TI_STRIDE * (code - 1)
            p = fis_i[tr + TI_F_PARAMS]
            if fis_i[tr + TI_TYPE] == TERM_CONSTANT:
                z = fis_f[p]
            else:
                z = fis_f[p + n_in]
                for v in range(n_in):
                    z += fis_f[p + v] * work[w_x + v]
            work[w_sums + 2 * o] += strength * z
            work[w_sums + 2 * o + 1] += strength
        elif sum_merge:
            work[code - 1] += strength  # sum aggregation, product implication
        else:
            # max() compiles to a select: no mispredicted branch per rule.
            work[code - 1] = max(work[code - 1], strength)


@njit(cache=True, nogil=True, error_model="numpy")
def _activate(fis_i, fis_f, work):
    """fuzzylite's activation methods on the per-rule strengths in ``work[w_rules:]``, in
    place: the rules not triggered get 0 (Proportional: every strength divided by their sum).
    First / Last / Highest / Lowest count rules in the written order (ties: the earlier rule),
    as pyfuzzylite does."""
    act = fis_i[H_ACTIVATION]
    n_rules = fis_i[H_N_RULES]
    w = fis_i[H_W_RULES]
    order = fis_i[H_OFF_ORDER]
    n_keep = fis_i[H_ACT_RULES]
    thr = fis_f[fis_i[H_F_ACT]]
    if act == ACT_FIRST or act == ACT_LAST:
        kept = 0
        for k in range(n_rules):
            i = k if act == ACT_FIRST else n_rules - 1 - k
            r = fis_i[order + n_rules + i]  # compiled index of written rule i
            d = work[w + r]
            if kept < n_keep and d > 0.0 and d >= thr:
                kept += 1
            else:
                work[w + r] = 0.0
    elif act == ACT_HIGHEST or act == ACT_LOWEST:
        # Pick n_keep times the extreme positive strength (earlier rule on ties), marking the
        # picked ones negative; then drop the others and restore the signs.
        for _ in range(n_keep):
            best = -1
            for i in range(n_rules):
                r = fis_i[order + n_rules + i]
                d = work[w + r]
                if d > 0.0 and (best < 0 or (d > work[w + best] if act == ACT_HIGHEST
                                             else d < work[w + best])):
                    best = r
            if best < 0:
                break
            work[w + best] = -work[w + best]
        for r in range(n_rules):
            d = work[w + r]
            work[w + r] = -d if d < 0.0 else 0.0
    elif act == ACT_PROPORTIONAL:
        total = 0.0
        for r in range(n_rules):
            if work[w + r] > 0.0:
                total += work[w + r]
        if total > 0.0:
            for r in range(n_rules):
                if work[w + r] > 0.0:
                    work[w + r] /= total
    elif act == ACT_THRESHOLD:
        cmp = fis_i[H_ACT_CMP]
        for r in range(n_rules):
            d = work[w + r]
            if cmp == CMP_LT:
                keep = d < thr
            elif cmp == CMP_LE:
                keep = d <= thr
            elif cmp == CMP_EQ:
                keep = d == thr
            elif cmp == CMP_NE:
                keep = d != thr
            elif cmp == CMP_GE:
                keep = d >= thr
            else:
                keep = d > thr
            if not keep:
                work[w + r] = 0.0


# --- the kernel --------------------------------------------------------------------------------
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
        variable's default value. A system compiled with ``normalized=True`` writes each
        output mapped linearly from its range onto [0, 1] (clipped to it).

    Notes
    -----
    Systems whose inputs use fast cells and whose outputs are all fast centroids or Sugeno
    levels (:attr:`CompiledFIS.all_fast`) run :func:`infer_fast`; every other system runs the
    general engine. They compute the same memberships, firing strengths and areas
    (tests/test_fuzzy_fast.py checks it).
    """
    if fis_i[H_ALL_FAST] == 1:
        infer_fast(fis_i, fis_f, work, inputs, outputs)
        return
    n_in = fis_i[H_N_IN]
    n_out = fis_i[H_N_OUT]
    n_terms = fis_i[H_N_TERMS]
    off_in = fis_i[H_OFF_IN]
    f_off_in = fis_i[H_F_OFF_IN]
    off_out = fis_i[H_OFF_OUT]
    f_off_out = fis_i[H_F_OFF_OUT]
    off_tt = fis_i[H_OFF_TERMS]
    and_m = fis_i[H_AND_METHOD]
    or_m = fis_i[H_OR_METHOD]
    sugeno = fis_i[H_FIS_TYPE] != TYPE_MAMDANI  # some outputs take weighted levels
    per_rule = fis_i[H_PER_RULE] == 1
    sum_merge = fis_i[H_AGGREGATION] == AGG_SUM and not per_rule
    activation = fis_i[H_ACTIVATION] != ACT_GENERAL  # (then per_rule too)
    fast = fis_i[H_FAST_INPUTS] == 1
    stride = 1 + n_in + n_out
    off_r = fis_i[H_OFF_RULES]
    off_w = fis_i[H_F_OFF_RULES]
    off_gr = fis_i[H_OFF_GROUPS]
    w_x = fis_i[H_W_X]
    w_sums = fis_i[H_W_SUMS]
    w_rules = fis_i[H_W_RULES]

    # Reset the output activations (and the Sugeno sums and per-rule strengths).
    for g in range(fis_i[off_out + OUT_FIRST], n_terms):
        work[g] = 0.0
    if sugeno:
        for k in range(2 * n_out):
            work[w_sums + k] = 0.0
    if per_rule:
        for r in range(fis_i[H_N_RULES]):
            work[w_rules + r] = 0.0

    # Fuzzification, with inputs clamped to their variable's range.
    n0 = fis_i[off_in + IN_N_TERMS]
    first0 = fis_i[off_in + IN_FIRST]
    n1 = fis_i[off_in + IN_STRIDE + IN_N_TERMS] if n_in >= 2 else 0
    first1 = fis_i[off_in + IN_STRIDE + IN_FIRST] if n_in >= 2 else 0
    t_lo = 0
    t_hi = n0 + 1
    u_lo = 0
    u_hi = n1 + 1
    nan_input = False
    for v in range(n_in):
        x = inputs[v]
        if x != x:
            nan_input = True
            x = 0.0
        fb = f_off_in + INF_STRIDE * v
        if x < fis_f[fb + INF_LO]:
            x = fis_f[fb + INF_LO]
        elif x > fis_f[fb + INF_HI]:
            x = fis_f[fb + INF_HI]
        work[w_x + v] = x
        ib = off_in + IN_STRIDE * v
        first = fis_i[ib + IN_FIRST]
        if fast:
            # Uniform triangular partition: only the two terms of the cell are non-zero. The
            # cell by arithmetic, corrected once against the stored peaks (rounding); the
            # general path's formulas (d - x) / (d - c) falling, (x - a) / (b - a) rising.
            n = fis_i[ib + IN_N_TERMS]
            fp = fis_i[ib + IN_F_PEAKS]
            k = int((x - fis_f[fb + INF_P0]) * fis_f[fb + INF_INV_STEP])
            k = min(max(k, 0), n - 2)
            if x < fis_f[fp + k] and k > 0:
                k -= 1
            elif x > fis_f[fp + k + 1] and k < n - 2:
                k += 1
            p_lo = fis_f[fp + k]
            p_hi = fis_f[fp + k + 1]
            work[first + k] = (p_hi - x) / (p_hi - p_lo)
            work[first + k + 1] = (x - p_lo) / (p_hi - p_lo)
            if v == 0:
                t_lo = k
                t_hi = k + 2
            else:
                u_lo = k
                u_hi = k + 2
        else:
            for g in range(first, first + fis_i[ib + IN_N_TERMS]):
                work[g] = _term_mu(fis_i, fis_f, g, x)

    # Rule firing. Rules are grouped (compile time) by the terms (t0, t1) they require of
    # inputs 0 and 1, so only the cells of non-zero pairs are visited (with fast cells, only
    # the input cell's four); the last cell holds the other rules.
    for t in range(t_lo, t_hi):
        a0 = work[first0 + t] if t < n0 else 0.0
        if t < n0 and not a0 > 0.0:
            continue
        for u in range(u_lo, u_hi if t < n0 else u_lo + 1):
            # In a cell (t, u < n1) both premises are known non-zero "and" premises: start
            # from their conjunction and evaluate only the inputs after them.
            paired = t < n0 and u < n1
            a1 = work[first1 + u] if paired else 0.0
            if paired and not a1 > 0.0:
                continue
            pair = 1.0
            if paired:
                if and_m == AND_MIN:
                    pair = min(a0, a1)
                elif and_m == AND_PROD:
                    pair = a0 * a1
                else:
                    pair = _tnorm(and_m, a0, a1)
            v_first = 2 if paired else 0
            cell = off_gr + 2 * (t * (n1 + 1) + u)
            for r in range(fis_i[cell], fis_i[cell + 1]):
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
                        elif and_m == AND_PROD:
                            strength *= m
                        else:
                            strength = _tnorm(and_m, strength, m)
                    elif or_m == OR_MAX:
                        if m > strength:
                            strength = m
                    elif or_m == OR_PROBOR:
                        strength = strength + m - strength * m
                    else:
                        strength = _snorm(or_m, strength, m)
                strength *= fis_f[off_w + r]
                if strength <= 0.0:
                    continue
                if per_rule:
                    work[w_rules + r] = strength
                    if activation:
                        continue  # triggered below, after the activation method
                _conclude(fis_i, fis_f, work, base, strength, n_in, n_out, sugeno, sum_merge)
    if activation:
        _activate(fis_i, fis_f, work)
        for r in range(fis_i[H_N_RULES]):
            strength = work[w_rules + r]
            if strength > 0.0:
                _conclude(fis_i, fis_f, work, off_r + r * stride, strength, n_in, n_out, sugeno,
                          sum_merge)
    if fast:
        # The input slots the fast path wrote, back to zero (the others were never touched).
        work[first0 + t_lo] = 0.0
        work[first0 + t_lo + 1] = 0.0
        work[first1 + u_lo] = 0.0
        work[first1 + u_lo + 1] = 0.0

    # Defuzzification, one output at a time.
    method = fis_i[H_DEFUZZ]
    store = method != DEFUZZ_CENTROID  # the centroid needs only the running sums
    clip = fis_i[H_IMPLICATION] == IMP_MIN
    normalize = fis_i[H_NORMALIZE] == 1
    wb = fis_i[H_W_BREAKS]
    wl = fis_i[H_W_LINES]
    wp = fis_i[H_W_PIECES]
    matlab = fis_i[H_MATLAB] == 1
    n_quad = 0
    for o in range(n_out):
        fo = f_off_out + OUTF_STRIDE * o
        if nan_input:
            outputs[o] = np.nan
            continue
        base_o = off_out + OUT_STRIDE * o
        mode = fis_i[base_o + OUT_MODE]
        default = fis_f[fo + OUTF_DEFAULT]
        nt = fis_i[base_o + OUT_N_TERMS]
        first = fis_i[base_o + OUT_FIRST]
        y_out = default
        if mode == MODE_QUAD or mode == MODE_GRID:
            n_quad += 1
            continue
        if mode == MODE_TSUKAMOTO:
            num = 0.0
            den = 0.0
            for g in range(first, first + nt):
                w = work[g]
                if w > 0.0:
                    t = off_tt + TI_STRIDE * g
                    p = fis_i[t + TI_F_PARAMS]
                    num += w * tsukamoto_level(fis_i[t + TI_TYPE], fis_f[p], fis_f[p + 1], w)
                    den += w
            if den > 0.0:
                y_out = num / den if fis_i[H_LEVEL_DEFUZZ] == DEFUZZ_WTAVER else num
        elif mode == MODE_SUGENO:
            den = work[w_sums + 2 * o + 1]
            if matlab:
                # MATLAB's evalfis divides by the strengths of all rules (those without a
                # conclusion on this output add z = 0), and returns the middle of the range
                # when no rule fires at all.
                den = 0.0
                for r in range(fis_i[H_N_RULES]):
                    den += work[w_rules + r]
                if not den > 0.0:
                    default = 0.5 * (fis_f[fo + OUTF_LO] + fis_f[fo + OUTF_HI])
                    y_out = default
            if den > 0.0:
                num = work[w_sums + 2 * o]
                y_out = num / den if fis_i[H_LEVEL_DEFUZZ] == DEFUZZ_WTAVER else num
        elif mode == MODE_FAST:
            area2, moment6 = _uniform_centroid(fis_i, fis_f, work, base_o, clip)
            if area2 > 0.0:
                y_out = moment6 / (3.0 * area2)
        else:
            # Exact: piecewise-linear terms, max aggregation (MODE_EXACT).
            fired = False
            for g in range(first, first + nt):
                if work[g] > 0.0:
                    fired = True
                    break
            if fired:
                area = 0.0  # twice the area and six times the first moment: divide once at the end
                moment = 0.0
                n_pieces = 0
                # The range is cut at the terms' vertices (sorted at compile time); on each static
                # interval every term is a precompiled line, listed only where non-zero. Inside an
                # interval the extra breakpoints are the clip points, and the crossings of the
                # clipped lines, which the envelope walk below finds.
                n_static = fis_i[base_o + OUT_N_STATIC]
                f_breaks = fis_i[base_o + OUT_F_STATIC]
                i_cover = fis_i[base_o + OUT_I_COVER]
                # f_lines + 3 q: the slot of cover-list entry q.
                f_lines = fis_i[base_o + OUT_F_LINES] - 3 * (i_cover + n_static)
                for k in range(n_static - 1):
                    x0 = fis_f[f_breaks + k]
                    x1 = fis_f[f_breaks + k + 1]
                    # Active terms here as lines: value at x0, slope, clip level (the first two also
                    # in registers for the common case of a partition).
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
                        p1, p2 = _clip_points(x0, x1, n_lines, v0a, sa, ca, ia, v0b, sb, cb,
                                              ib, clip)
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
                            fa, xm, fm, fb = _envelope_piece(a, b, x0, n_lines, v0a, sa, ca,
                                                             v0b, sb, cb)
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
                            if vj > vc or (vj == vc
                                           and work[lv + 2 * j + 1] > work[lv + 2 * cur + 1]):
                                cur = j
                        # The upper envelope of lines is convex: walk it left to right, switching to
                        # the steeper line that overtakes the current one first.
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
                if not area > 0.0:
                    y_out = default
                elif method == DEFUZZ_CENTROID:
                    y_out = moment / (3.0 * area)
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
                                rest = max(target - acc, 0.0)
                                # fa u + slope u^2 / 2 = rest for u in [0, h], cancellation-free.
                                den = fa + math.sqrt(max(fa * fa + 2.0 * slope * rest, 0.0))
                                u_root = 2.0 * rest / den if den > 0.0 else 0.0
                                y = ya + min(max(u_root, 0.0), h)
                                if side == 0:
                                    y_lo = y
                                    found_lo = True
                                else:
                                    y_hi = y
                            if acc + a_i > half + tol:
                                break
                        acc += a_i
                    y_out = 0.5 * (y_lo + y_hi)
                else:
                    # Maxima: the set where mu is maximal; its centroid (mean of its points if it
                    # has no length), as MATLAB and scikit-fuzzy define mom on their grids, or its
                    # smallest / largest point.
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
                    smallest = np.inf
                    largest = -np.inf
                    for i in range(n_pieces):
                        q = wp + 4 * i
                        ya = work[q]
                        yb = work[q + 1]
                        fa_top = work[q + 2] >= top - tol
                        fb_top = work[q + 3] >= top - tol
                        if fa_top and fb_top:
                            length += yb - ya
                            first_moment += 0.5 * (yb * yb - ya * ya)
                        if fa_top:
                            smallest = min(smallest, ya)
                            largest = max(largest, ya)
                            if ya != last_point:
                                point_sum += ya
                                n_points += 1
                                last_point = ya
                        if fb_top:
                            smallest = min(smallest, yb)
                            largest = max(largest, yb)
                            if yb != last_point:
                                point_sum += yb
                                n_points += 1
                                last_point = yb
                    if method == DEFUZZ_SOM:
                        y_out = smallest
                    elif method == DEFUZZ_LOM:
                        y_out = largest
                    elif length > 0.0:
                        y_out = first_moment / length
                    else:
                        y_out = point_sum / n_points
        if normalize:
            lo = fis_f[fo + OUTF_LO]
            y_out = (y_out - lo) / (fis_f[fo + OUTF_HI] - lo)
            y_out = 0.0 if y_out < 0.0 else (1.0 if y_out > 1.0 else y_out)
        outputs[o] = y_out
    if n_quad > 0:
        _quad_outputs(fis_i, fis_f, work, outputs)


@njit(cache=True, nogil=True, error_model="numpy")
def infer_fast(fis_i, fis_f, work, inputs, outputs):
    """:func:`infer` for a system with :attr:`CompiledFIS.all_fast` (two uniform triangular
    partitions, "and" rules of one term of each, fast-centroid or Sugeno outputs); arguments
    as :func:`infer`. Undefined for other systems.

    It calls no function that takes an array, so numba drops the atomic reference counting of
    its array arguments: called directly from a compiled loop it is faster than :func:`infer`
    (which keeps that counting: about 50 ns per call on the CI machine).
    """
    n_out = fis_i[H_N_OUT]
    off_in = fis_i[H_OFF_IN]
    f_off_in = fis_i[H_F_OFF_IN]
    off_out = fis_i[H_OFF_OUT]
    f_off_out = fis_i[H_F_OFF_OUT]
    sugeno = fis_i[H_FIS_TYPE] == TYPE_SUGENO
    stride = 3 + n_out
    off_r = fis_i[H_OFF_RULES]
    off_w = fis_i[H_F_OFF_RULES]
    off_gr = fis_i[H_OFF_GROUPS]
    w_sums = fis_i[H_W_SUMS]
    n_terms = fis_i[H_N_TERMS]
    for g in range(fis_i[off_out + OUT_FIRST], n_terms):
        work[g] = 0.0
    for k in range(2 * n_out):
        work[w_sums + k] = 0.0
    # The cell of each input by arithmetic (see infer for the formulas).
    x0 = inputs[0]
    x1 = inputs[1]
    nan_input = x0 != x0 or x1 != x1
    k0 = k1 = 0
    lo0 = hi0 = lo1 = hi1 = 0.0
    for v in range(2):
        fb = f_off_in + INF_STRIDE * v
        x = x0 if v == 0 else x1
        x = max(min(x, fis_f[fb + INF_HI]), fis_f[fb + INF_LO]) if x == x else fis_f[fb + INF_LO]
        ib = off_in + IN_STRIDE * v
        n = fis_i[ib + IN_N_TERMS]
        fp = fis_i[ib + IN_F_PEAKS]
        k = int((x - fis_f[fb + INF_P0]) * fis_f[fb + INF_INV_STEP])
        k = min(max(k, 0), n - 2)
        if x < fis_f[fp + k] and k > 0:
            k -= 1
        elif x > fis_f[fp + k + 1] and k < n - 2:
            k += 1
        p_lo = fis_f[fp + k]
        p_hi = fis_f[fp + k + 1]
        if v == 0:
            x0 = x
            k0 = k
            lo0 = (p_hi - x) / (p_hi - p_lo)
            hi0 = (x - p_lo) / (p_hi - p_lo)
        else:
            x1 = x
            k1 = k
            lo1 = (p_hi - x) / (p_hi - p_lo)
            hi1 = (x - p_lo) / (p_hi - p_lo)
    # The (at most four) rules of the cell.
    n1 = fis_i[off_in + IN_STRIDE + IN_N_TERMS]
    and_min = fis_i[H_AND_METHOD] == AND_MIN
    off_tt = fis_i[H_OFF_TERMS]
    for ci in range(2):
        a0 = lo0 if ci == 0 else hi0
        if not a0 > 0.0:
            continue
        for cj in range(2):
            a1 = lo1 if cj == 0 else hi1
            if not a1 > 0.0:
                continue
            pair = min(a0, a1) if and_min else a0 * a1
            cell = off_gr + 2 * ((k0 + ci) * (n1 + 1) + k1 + cj)
            for r in range(fis_i[cell], fis_i[cell + 1]):
                strength = pair * fis_f[off_w + r]
                if not strength > 0.0:
                    continue
                base = off_r + r * stride
                for o in range(n_out):
                    code = fis_i[base + 3 + o]
                    if code <= 0:
                        continue
                    if sugeno:
                        tr = off_tt + TI_STRIDE * (code - 1)
                        p = fis_i[tr + TI_F_PARAMS]
                        z = fis_f[p]
                        if fis_i[tr + TI_TYPE] == TERM_LINEAR:
                            z = fis_f[p] * x0 + fis_f[p + 1] * x1 + fis_f[p + 2]
                        work[w_sums + 2 * o] += strength * z
                        work[w_sums + 2 * o + 1] += strength
                    else:
                        # max() compiles to a select: no mispredicted branch per rule.
                        work[code - 1] = max(work[code - 1], strength)
    clip = fis_i[H_IMPLICATION] == IMP_MIN
    wtaver = fis_i[H_DEFUZZ] == DEFUZZ_WTAVER
    for o in range(n_out):
        base_o = off_out + OUT_STRIDE * o
        fo = f_off_out + OUTF_STRIDE * o
        y = fis_f[fo + OUTF_DEFAULT]
        if sugeno:
            den = work[w_sums + 2 * o + 1]
            if den > 0.0:
                y = work[w_sums + 2 * o] / den if wtaver else work[w_sums + 2 * o]
        else:
            area2, moment6 = _uniform_centroid(fis_i, fis_f, work, base_o, clip)
            if area2 > 0.0:
                y = moment6 / (3.0 * area2)
        if fis_i[H_NORMALIZE] == 1:
            lo = fis_f[fo + OUTF_LO]
            y = (y - lo) / (fis_f[fo + OUTF_HI] - lo)
            y = 0.0 if y < 0.0 else (1.0 if y > 1.0 else y)
        outputs[o] = np.nan if nan_input else y


@njit(cache=True, nogil=True, error_model="numpy")
def _quad_outputs(fis_i, fis_f, work, outputs):
    """The ``MODE_QUAD`` outputs of :func:`infer` (activations already in ``work``)."""
    method = fis_i[H_DEFUZZ]
    for o in range(fis_i[H_N_OUT]):
        base_o = fis_i[H_OFF_OUT] + OUT_STRIDE * o
        mode = fis_i[base_o + OUT_MODE]
        if mode != MODE_QUAD and mode != MODE_GRID:
            continue
        fo = fis_i[H_F_OFF_OUT] + OUTF_STRIDE * o
        first = fis_i[base_o + OUT_FIRST]
        fired = False
        for g in range(first, first + fis_i[base_o + OUT_N_TERMS]):
            if work[g] > 0.0:
                fired = True
                break
        if fis_i[base_o + OUT_MODE] == MODE_GRID:
            y = _grid_output(fis_i, fis_f, work, o, method)
        else:
            y = (_quad_output(fis_i, fis_f, work, o, method) if fired
                 else fis_f[fo + OUTF_DEFAULT])
        if fis_i[H_NORMALIZE] == 1:
            lo = fis_f[fo + OUTF_LO]
            y = (y - lo) / (fis_f[fo + OUTF_HI] - lo)
            y = 0.0 if y < 0.0 else (1.0 if y > 1.0 else y)
        outputs[o] = y


@njit(cache=True, error_model="numpy")
def aggregated_array(fis_i, fis_f, work, o, ys, out):
    """The aggregated set of output ``o`` at every ``ys[i]`` into ``out[i]``, after an
    :func:`infer` call left its activations (and, for systems compiled with per-rule strengths,
    each rule's) in ``work``: the set the defuzzifiers integrate (for ``explain``)."""
    for i in range(ys.shape[0]):
        out[i] = _aggregated(fis_i, fis_f, work, o, ys[i])


@njit(cache=True, error_model="numpy")
def implied_array(fis_i, fis_f, g, alpha, ys, out):
    """The implied set of global output term ``g`` at firing strength ``alpha`` (the system's
    implication: clip or scale) at every ``ys[i]`` into ``out[i]`` (for ``explain``)."""
    clip = fis_i[H_IMPLICATION] == IMP_MIN
    for i in range(ys.shape[0]):
        out[i] = _implied(fis_i, fis_f, g, alpha, clip, ys[i])


@njit(cache=True, nogil=True, error_model="numpy")
def _grid_output(fis_i, fis_f, work, o, method):
    """Defuzzify output ``o`` as MATLAB's evalfis does (``MODE_GRID``): the aggregated set on
    ``H_SAMPLES`` points ``lo + step i`` (``step = (hi - lo) / (n - 1)``), then MATLAB's sums:
    centroid ``sum mu y / sum mu``; bisector the first sample where the running sum reaches
    half; mean of maxima the mean index of the samples equal to the maximum; smallest / largest
    of maxima the one smallest / largest in magnitude. A zero sum gives the middle of the
    range."""
    fo = fis_i[H_F_OFF_OUT] + OUTF_STRIDE * o
    lo = fis_f[fo + OUTF_LO]
    hi = fis_f[fo + OUTF_HI]
    n = fis_i[H_SAMPLES]
    step = (hi - lo) / (n - 1)
    total = 0.0
    moment = 0.0
    top = 0.0
    for i in range(n):
        m = _aggregated(fis_i, fis_f, work, o, lo + step * i)
        total += m
        moment += m * (lo + step * i)
        if m > top:
            top = m
    if total == 0.0:
        return 0.5 * (lo + hi)
    if method == DEFUZZ_CENTROID:
        return moment / total
    if method == DEFUZZ_BISECTOR:
        acc = 0.0
        k = n - 1
        for i in range(n):
            acc += _aggregated(fis_i, fis_f, work, o, lo + step * i)
            if acc >= total / 2:
                k = i
                break
        return lo + step * k
    count = 0
    index_sum = 0.0
    best_small = 0
    best_large = 0
    d_small = 2.0 ** 31 - 1.0
    d_large = -(2.0 ** 31 - 1.0)
    for i in range(n):
        if _aggregated(fis_i, fis_f, work, o, lo + step * i) == top:
            count += 1
            index_sum += i
            d = abs(lo + step * i)
            if d_small > d:
                d_small = d
                best_small = i
            if d_large < d:
                d_large = d
                best_large = i
    if method == DEFUZZ_SOM:
        return lo + step * best_small
    if method == DEFUZZ_LOM:
        return lo + step * best_large
    return lo + step * index_sum / count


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
