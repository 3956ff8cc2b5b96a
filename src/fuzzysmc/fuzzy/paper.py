"""The paper's fuzzy supervisors FLS1 (Tables I, II; eq. 22) and FLS2 (Table III; eq. 23).

The tables are written exactly as printed: rows are the derivative input (de, or ds), top to
bottom, and columns the error input (e, or s), left to right. Every variable has five triangular,
uniformly distributed terms; the outer terms' outer feet lie one spacing outside the range, so the
terms form a uniform partition of the range. Scaling to physical units belongs to the controllers:
FLS1 takes e and de on [-1, 1], FLS2 takes |s| and |ds| on [0, 1], and every output lies on
[0, 1]. See docs/paper-notes.md, "Fuzzy supervisors (Tables I-III, eq. 22-23)".
"""

from __future__ import annotations

from .system import FuzzySystem, InputVariable, OutputVariable, table_rules
from .terms import uniform_triangles

#: Levels of e and de (the paper's list repeats "NB"; the fifth level is PB).
SIGNED_LEVELS = ("NB", "N", "Z", "P", "PB")
#: Levels of |s|, |ds| and of every output.
POSITIVE_LEVELS = ("Z", "PS", "PM", "P", "PB")

#: Table I, lambda: rows de = NB..PB, columns e = NB..PB.
TABLE_LAMBDA = (
    ("Z", "Z", "Z", "PS", "PM"),
    ("Z", "PS", "PS", "PS", "PM"),
    ("Z", "PS", "PM", "P", "PB"),
    ("PM", "P", "P", "P", "PB"),
    ("PM", "P", "PB", "PB", "PB"),
)
#: Table II, beta: rows de = NB..PB, columns e = NB..PB.
TABLE_BETA = (
    ("PB", "Z", "PB", "PS", "Z"),
    ("PB", "P", "P", "PM", "Z"),
    ("P", "P", "PM", "PS", "Z"),
    ("PM", "P", "PS", "PS", "Z"),
    ("PM", "PS", "Z", "Z", "Z"),
)
#: Table III, K, as printed: rows ds = Z..PB, columns s = Z..PB (K = PB at s = ds = Z).
TABLE_K = (
    ("PB", "PB", "P", "P", "PM"),
    ("PB", "P", "P", "PM", "PS"),
    ("PB", "P", "PM", "PS", "Z"),
    ("P", "PM", "PS", "PS", "Z"),
    ("PM", "PS", "PS", "Z", "Z"),
)

ORIENTATIONS = ("text", "paper")

_MIRROR = dict(zip(POSITIVE_LEVELS, reversed(POSITIVE_LEVELS), strict=True))


def mirror_levels(table: tuple[tuple[str, ...], ...]) -> tuple[tuple[str, ...], ...]:
    """Swap the output levels Z <-> PB and PS <-> P (PM stays) in every cell."""
    return tuple(tuple(_MIRROR[c] for c in row) for row in table)


def flip_axes(table: tuple[tuple[str, ...], ...]) -> tuple[tuple[str, ...], ...]:
    """Reverse both input axes: cell (i, j) takes cell (4 - i, 4 - j)."""
    return tuple(tuple(reversed(row)) for row in reversed(table))


#: Table III in the "text" orientation (K small near the sliding surface, large far from it):
#: the printed table with its output levels mirrored; for this table that is the same as
#: reversing both input axes (checked in the tests).
TABLE_K_TEXT = mirror_levels(TABLE_K)


def fls1() -> FuzzySystem:
    """FLS1: inputs ``e``, ``de`` on [-1, 1] (NB N Z P PB), outputs ``lambda``, ``beta`` on
    [0, 1] (Z PS PM P PB); 25 rules (eq. 22) from Tables I and II; max-min inference and
    centroid defuzzification."""
    e = InputVariable("e", (-1.0, 1.0), uniform_triangles(SIGNED_LEVELS, -1.0, 1.0))
    de = InputVariable("de", (-1.0, 1.0), uniform_triangles(SIGNED_LEVELS, -1.0, 1.0))
    lam = OutputVariable("lambda", (0.0, 1.0), uniform_triangles(POSITIVE_LEVELS, 0.0, 1.0))
    beta = OutputVariable("beta", (0.0, 1.0), uniform_triangles(POSITIVE_LEVELS, 0.0, 1.0))
    rules = table_rules("de", SIGNED_LEVELS, "e", SIGNED_LEVELS,
                        {"lambda": TABLE_LAMBDA, "beta": TABLE_BETA})
    return FuzzySystem((e, de), (lam, beta), rules, and_method="min", or_method="max",
                       implication="min", aggregation="max", defuzzification="centroid",
                       name="FLS1")


def fls2(orientation: str = "text") -> FuzzySystem:
    """FLS2: inputs ``s``, ``ds`` on [0, 1] (the controller feeds |s| and |ds| already scaled),
    output ``K`` on [0, 1]; 25 rules (eq. 23) from Table III.

    Parameters
    ----------
    orientation : {"text", "paper"}
        ``"text"`` (default): K small near the sliding surface and large far from it, as the
        paper's text says (:data:`TABLE_K_TEXT`); ``"paper"``: Table III exactly as printed.
    """
    if orientation not in ORIENTATIONS:
        from ..errors import ConfigError
        raise ConfigError(f"fls2.orientation = {orientation!r}: must be one of "
                          f"{', '.join(map(repr, ORIENTATIONS))}")
    table = TABLE_K_TEXT if orientation == "text" else TABLE_K
    s = InputVariable("s", (0.0, 1.0), uniform_triangles(POSITIVE_LEVELS, 0.0, 1.0))
    ds = InputVariable("ds", (0.0, 1.0), uniform_triangles(POSITIVE_LEVELS, 0.0, 1.0))
    k = OutputVariable("K", (0.0, 1.0), uniform_triangles(POSITIVE_LEVELS, 0.0, 1.0))
    rules = table_rules("ds", POSITIVE_LEVELS, "s", POSITIVE_LEVELS, {"K": table})
    return FuzzySystem((s, ds), (k,), rules, and_method="min", or_method="max",
                       implication="min", aggregation="max", defuzzification="centroid",
                       name=f"FLS2-{orientation}")
