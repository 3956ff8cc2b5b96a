"""Control surfaces of fuzzy systems: the lambda, beta and K surfaces (the paper's Figs 4-6).

Examples
--------
>>> from fuzzysmc.fuzzy import fls1
>>> from fuzzysmc.fuzzy.surfaces import surface
>>> e, de, lam = surface(fls1(), "lambda", n=5)
>>> lam.shape, round(float(lam[2, 2]), 6)   # e = de = 0: only (Z, Z) -> PM fires
((5, 5), 0.5)
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..errors import ConfigError
from ..files import atomic_write
from .paper import ORIENTATIONS, fls1, fls2
from .system import FuzzySystem

if TYPE_CHECKING:
    from matplotlib.figure import Figure


def surface(system: FuzzySystem, output: str, x_input: str | None = None,
            y_input: str | None = None, n: int = 41
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Evaluate ``output`` on an ``n`` x ``n`` grid of two inputs spanning their ranges.

    Parameters
    ----------
    system : a system with two inputs (or more, the others at the middle of their range)
    output : output variable name
    x_input, y_input : input names (default: the first and second input)
    n : grid points per axis (>= 2)

    Returns
    -------
    X, Y, Z : (n, n) arrays; ``X`` varies along columns, ``Y`` along rows, ``Z`` the output.
    """
    if not isinstance(n, int) or n < 2:
        raise ConfigError(f"surface.n = {n!r}: must be an integer >= 2")
    names = system.input_names
    if len(names) < 2:
        raise ConfigError(f"surface: system {system.name!r} has fewer than two inputs")
    xi = system.input(x_input or names[0])
    yi = system.input(y_input or names[1])
    if xi.name == yi.name:
        raise ConfigError(f"surface: x_input and y_input are both {xi.name!r}")
    k = system.output_names.index(system.output(output).name)
    X, Y = np.meshgrid(np.linspace(xi.lo, xi.hi, n), np.linspace(yi.lo, yi.hi, n))
    cols = {v.name: np.full(X.shape, 0.5 * (v.lo + v.hi)) for v in system.inputs}
    cols[xi.name] = X
    cols[yi.name] = Y
    return X, Y, system.evaluate(cols)[..., k]


def surface_plot(system: FuzzySystem, output: str, *, x_input: str | None = None,
                 y_input: str | None = None, n: int = 41, title: str | None = None,
                 labels: tuple[str, str, str] | None = None) -> Figure:
    """The surface of ``output`` as a 3-D :class:`~matplotlib.figure.Figure`, its z axis on the
    output's range; ``labels`` (x, y, z) default to the variable names."""
    from ..analysis.plots import surface_figure

    X, Y, Z = surface(system, output, x_input, y_input, n)
    xi = x_input or system.input_names[0]
    yi = y_input or system.input_names[1]
    xlabel, ylabel, zlabel = labels or (xi, yi, output)
    out = system.output(output)
    return surface_figure(X, Y, Z, xlabel=xlabel, ylabel=ylabel, zlabel=zlabel,
                          title=title or f"{system.name}: {output}({xi}, {yi})",
                          zlim=(out.lo, out.hi))


def plot_surface(system: FuzzySystem, output: str, path: str | Path, *,
                 x_input: str | None = None, y_input: str | None = None, n: int = 41,
                 title: str | None = None) -> Path:
    """Draw one surface as a 3-D plot (PNG, SVG or PDF by the file suffix, written
    atomically); return the path."""
    from ..analysis.plots import FIGURE_FORMATS, save_figure

    p = Path(path)
    fmt = p.suffix[1:].lower()
    if fmt not in FIGURE_FORMATS:
        raise ConfigError(f"plot_surface.path = {str(path)!r}: the suffix must be one of "
                          f"{', '.join('.' + f for f in FIGURE_FORMATS)}")
    fig = surface_plot(system, output, x_input=x_input, y_input=y_input, n=n, title=title)
    try:
        return save_figure(fig, p.with_suffix(""), formats=(fmt,))[0]
    except OSError as exc:
        raise ConfigError(f"cannot write {p}: {exc.strerror}") from None


def write_surface_csv(system: FuzzySystem, output: str, path: str | Path, n: int = 41) -> Path:
    """Write a surface as long-format CSV: columns x input, y input, output."""
    X, Y, Z = surface(system, output, n=n)
    p = Path(path)
    try:
        with atomic_write(p, newline="") as fh:
            w = csv.writer(fh)
            w.writerow([system.input_names[0], system.input_names[1], output])
            for x, y, z in zip(X.ravel(), Y.ravel(), Z.ravel(), strict=True):
                w.writerow([repr(float(x)), repr(float(y)), repr(float(z))])
    except OSError as exc:
        raise ConfigError(f"cannot write {p}: {exc.strerror}") from None
    return p


@dataclass(frozen=True)
class PaperSurface:
    """One of the paper's Figs 4-6: the system, its output, the file stem and the labels.

    ``fuzzysmc reproduce`` and ``fuzzysmc surfaces`` both draw from this list, so the two
    write the same file names and titles.
    """

    stem: str
    output: str
    orientation: str | None  # FLS2's Table III reading; None for FLS1
    title: str
    labels: tuple[str, str, str]

    def system(self) -> FuzzySystem:
        return fls1() if self.orientation is None else fls2(self.orientation)


def paper_surface_list(orientations: tuple[str, ...] = ORIENTATIONS) -> list[PaperSurface]:
    """Figs 4 and 5 (lambda, beta of FLS1) and Fig. 6 (K of FLS2) once per orientation."""
    out = [PaperSurface(f"fig0{4 + k}_{name}_surface", name, None,
                        f"FLS1: fuzzy surface of {sym}_i (Table {table})",
                        ("e (normalised)", "de (normalised)", f"{sym} (normalised)"))
           for k, (name, sym, table) in enumerate((("lambda", "\u03bb", "I"),
                                                   ("beta", "\u03b2", "II")))]
    out += [PaperSurface(f"fig06_K_surface_{o}", "K", o,
                         f"FLS2: fuzzy surface of K_i (Table III, orientation '{o}')",
                         ("|s| (normalised)", "|ds| (normalised)", "K (normalised)"))
            for o in orientations]
    return out


def paper_surfaces(out_dir: str | Path, orientations: tuple[str, ...] = ORIENTATIONS,
                   n: int = 41, fmt: str = "png") -> list[Path]:
    """The paper's Figs 4-6 as plots (``fmt`` png, svg or pdf) and CSV grids in ``out_dir``:
    ``fig04_lambda_surface``, ``fig05_beta_surface`` and ``fig06_K_surface_<orientation>``
    (the stems of ``fuzzysmc reproduce``); return the files written."""
    from ..analysis.plots import FIGURE_FORMATS, save_figure

    if fmt not in FIGURE_FORMATS:
        raise ConfigError(f"paper_surfaces.fmt = {fmt!r}: must be png, svg or pdf")
    for o in orientations:
        if o not in ORIENTATIONS:
            raise ConfigError(f"paper_surfaces.orientations: {o!r} is not one of "
                              f"{', '.join(ORIENTATIONS)}")
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(f"cannot create {out}: {exc.strerror}") from None
    files = []
    for spec in paper_surface_list(orientations):
        system = spec.system()
        fig = surface_plot(system, spec.output, n=n, title=spec.title, labels=spec.labels)
        try:
            files += save_figure(fig, out / spec.stem, formats=(fmt,))
        except OSError as exc:
            raise ConfigError(f"cannot write {out / spec.stem}.{fmt}: {exc.strerror}") from None
        files.append(write_surface_csv(system, spec.output, out / f"{spec.stem}.csv", n=n))
    return files
