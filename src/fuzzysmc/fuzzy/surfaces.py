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
from pathlib import Path

import numpy as np

from ..errors import ConfigError
from ..files import atomic_write
from .paper import ORIENTATIONS, fls1, fls2
from .system import FuzzySystem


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


def plot_surface(system: FuzzySystem, output: str, path: str | Path, *,
                 x_input: str | None = None, y_input: str | None = None, n: int = 41,
                 title: str | None = None) -> Path:
    """Draw one surface as a 3-D plot (PNG, SVG or PDF by the file suffix); return the path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    X, Y, Z = surface(system, output, x_input, y_input, n)
    xi = x_input or system.input_names[0]
    yi = y_input or system.input_names[1]
    fig = plt.figure(figsize=(6.0, 4.6))
    ax = fig.add_subplot(projection="3d")
    ax.plot_surface(X, Y, Z, cmap="viridis", edgecolor="k", linewidth=0.2, antialiased=True)
    ax.set_xlabel(xi)
    ax.set_ylabel(yi)
    ax.set_zlabel(output)
    ax.set_zlim(system.output(output).lo, system.output(output).hi)
    ax.view_init(elev=28, azim=-130)
    ax.set_title(title or f"{system.name}: {output}({xi}, {yi})")
    fig.tight_layout()
    p = Path(path)
    try:
        with atomic_write(p, "wb") as fh:  # no half-written image if interrupted
            fig.savefig(fh, format=p.suffix[1:].lower() or None, dpi=120)
    except OSError as exc:
        raise ConfigError(f"cannot write {p}: {exc.strerror}") from None
    finally:
        plt.close(fig)
    return p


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


def paper_surfaces(out_dir: str | Path, orientations: tuple[str, ...] = ORIENTATIONS,
                   n: int = 41, fmt: str = "png") -> list[Path]:
    """The paper's Figs 4-6: lambda and beta of FLS1, K of FLS2 in each orientation, as plots
    (``fmt`` png, svg or pdf) and CSV grids in ``out_dir``; return the files written."""
    if fmt not in ("png", "svg", "pdf"):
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
    f1 = fls1()
    for fig, name in (("fig04", "lambda"), ("fig05", "beta")):
        files.append(plot_surface(f1, name, out / f"{fig}_surface_{name}.{fmt}", n=n,
                                  title=f"FLS1 (Table {'I' if name == 'lambda' else 'II'}): "
                                        f"{name}(e, de)"))
        files.append(write_surface_csv(f1, name, out / f"{fig}_surface_{name}.csv", n=n))
    for o in orientations:
        f2 = fls2(o)
        files.append(plot_surface(f2, "K", out / f"fig06_surface_K_{o}.{fmt}", n=n,
                                  title=f"FLS2 (Table III, {o} orientation): K(|s|, |ds|)"))
        files.append(write_surface_csv(f2, "K", out / f"fig06_surface_K_{o}.csv", n=n))
    return files
