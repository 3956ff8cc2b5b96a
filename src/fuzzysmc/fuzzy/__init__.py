"""Mamdani fuzzy inference: terms, variables, rules, systems, the compiled exact-centroid kernel,
the paper's supervisors FLS1 / FLS2, and MATLAB ``.fis`` / fuzzylite ``.fll`` interop."""

from __future__ import annotations

from .fis import from_fis, read_fis, to_fis, write_fis
from .fll import to_fll, write_fll
from .inference import infer, infer_batch
from .paper import (
    ORIENTATIONS,
    TABLE_BETA,
    TABLE_K,
    TABLE_K_TEXT,
    TABLE_LAMBDA,
    fls1,
    fls2,
)
from .system import (
    CompiledFIS,
    FuzzySystem,
    InputVariable,
    OutputVariable,
    Rule,
    Variable,
    table_rules,
)
from .terms import (
    Gaussian,
    LeftShoulder,
    RightShoulder,
    Term,
    Trapezoid,
    Triangle,
    uniform_triangles,
)

__all__ = [
    "ORIENTATIONS",
    "TABLE_BETA",
    "TABLE_K",
    "TABLE_K_TEXT",
    "TABLE_LAMBDA",
    "CompiledFIS",
    "FuzzySystem",
    "Gaussian",
    "InputVariable",
    "LeftShoulder",
    "OutputVariable",
    "RightShoulder",
    "Rule",
    "Term",
    "Trapezoid",
    "Triangle",
    "Variable",
    "fls1",
    "fls2",
    "from_fis",
    "infer",
    "infer_batch",
    "read_fis",
    "table_rules",
    "to_fis",
    "to_fll",
    "uniform_triangles",
    "write_fis",
    "write_fll",
]
