"""The figures of the reproduction: the list of the paper's figures (and two more), and the
callables that draw each of them from the flown runs (drawn in worker processes)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import partial
from typing import Any

from ..analysis.metrics import CHANNEL_INPUT, CHANNELS
from ..params import QuadrotorParams
from ..sim.result import Result


@dataclass(frozen=True)
class FigureSpec:
    """One output figure: identifier (``fig11``), file stem and caption."""

    id: str
    stem: str
    caption: str


_CH_NAME = {"z": "altitude", "phi": "roll", "theta": "pitch", "psi": "yaw"}
FIGURES: tuple[FigureSpec, ...] = (
    FigureSpec("fig04", "fig04_lambda_surface", "Fig. 4. Fuzzy surface for the lambda_i gains "
               "(FLS1, Table I; normalised inputs and output)."),
    FigureSpec("fig05", "fig05_beta_surface", "Fig. 5. Fuzzy surface for the beta_i gains "
               "(FLS1, Table II)."),
    FigureSpec("fig06", "fig06_K_surface", "Fig. 6. Fuzzy surface for the K_i gains (FLS2, "
               "Table III) in both orientations: 'text' (K small near the sliding surface) and "
               "'paper' (Table III as printed)."),
    *(FigureSpec(f"fig{7 + i:02d}", f"fig{7 + i:02d}_gains_{ch}",
                 f"Fig. {7 + i}. Time evolution of the fuzzy gains-scheduled ISMC gains "
                 f"lambda, beta, K: {_CH_NAME[ch]} dynamics.") for i, ch in enumerate(CHANNELS)),
    *(FigureSpec(f"fig{11 + i:02d}", f"fig{11 + i:02d}_step_{ch}",
                 f"Fig. {11 + i}. Closed-loop step responses of the {_CH_NAME[ch]} dynamics, "
                 "with a zoom around the disturbance.") for i, ch in enumerate(CHANNELS)),
    *(FigureSpec(f"fig{15 + i:02d}", f"fig{15 + i:02d}_control_{CHANNEL_INPUT[ch][1]}_{ch}",
                 f"Fig. {15 + i}. Control law {CHANNEL_INPUT[ch][1]} (applied) for the "
                 f"{_CH_NAME[ch]} dynamics, with a zoom on the switching at the disturbance.")
      for i, ch in enumerate(CHANNELS)),
    FigureSpec("rotors", "rotor_speeds", "Rotor speeds w1..w4 of every controller."),
    FigureSpec("path", "flight_path_3d", "3D flight path (x and y are not controlled in the "
               "paper's scenario, so the vehicle drifts)."),
)


def gain_units(channel: str) -> dict[str, str]:
    """Units of the scheduled gains (fuzzysmc.control.config): lambda 1/s, beta 1/s^2, K in the
    input's unit (N for z, N m for the angles)."""
    return {"lambda": "1/s", "beta": "1/s\u00b2", "K": CHANNEL_INPUT[channel][2]}


def surface_makers() -> dict[str, Callable[[], Any]]:
    """Figures 4-6: the surfaces are evaluated here (compiled fuzzy kernels, in this process);
    the returned callables only draw them. Titles and labels are those of ``fuzzysmc
    surfaces`` (:func:`fuzzysmc.fuzzy.surfaces.paper_surface_list`)."""
    from ..analysis import plots
    from ..fuzzy.surfaces import paper_surface_list, surface

    specs = paper_surface_list()
    makers: dict[str, Callable[[], Any]] = {}
    for spec in specs[:2]:
        X, Y, Z = surface(spec.system(), spec.output)
        xlabel, ylabel, zlabel = spec.labels
        makers[spec.stem[:5]] = partial(plots.surface_figure, X, Y, Z, xlabel=xlabel,
                                        ylabel=ylabel, zlabel=zlabel, title=spec.title)
    # Fig. 6 shows both orientations of Table III side by side on one z axis.
    grids = [(str(spec.orientation), *surface(spec.system(), "K")) for spec in specs[2:]]
    xlabel, ylabel, zlabel = specs[2].labels
    makers["fig06"] = lambda: plots.surfaces_side_by_side(
        grids, xlabel=xlabel, ylabel=ylabel, zlabel=zlabel,
        title="FLS2: fuzzy surface of K_i (Table III)")
    return makers


def figure_makers(results: Sequence[Result], gains_of: Sequence[Result],
                  t_dist: float | None, params: QuadrotorParams) -> dict[str, Callable[[], Any]]:
    """One callable per entry of :data:`FIGURES` that draws it from the runs: the surfaces
    (Figs 4-6), the gains of ``gains_of`` (Figs 7-10), step responses (11-14), control laws
    (15-18), rotor speeds and the 3D path."""
    from ..analysis import plots

    makers = surface_makers()
    for i, ch in enumerate(CHANNELS):
        makers[f"fig{7 + i:02d}"] = partial(plots.gains_figure, gains_of, ch, t_dist,
                                            units=gain_units(ch))
        makers[f"fig{11 + i:02d}"] = partial(plots.step_response_figure, results, ch, t_dist)
        makers[f"fig{15 + i:02d}"] = partial(plots.control_law_figure, results, ch, t_dist)
    limits = (params.w_min, params.w_max) if params.rotor_limits else None
    makers["rotors"] = lambda: plots.rotor_speeds_figure(results, limits)
    makers["path"] = lambda: plots.flight_path_figure(results)
    return makers
