"""Vehicle presets with sourced numbers (docs/vehicles.md lists each source and derivation).

Every preset is a :class:`fuzzysmc.QuadrotorParams`; its fields can be overridden
(``fs.vehicles.crazyflie().replace(m=0.032)``, or in TOML ``[vehicle] preset = "crazyflie"``
with other fields beside it). Numbers a source does not give are set to zero and said so
(rotor inertia, rotational friction): the physics they would add is then simply absent, not
borrowed from another vehicle.

Translational drag ``kappa1..3`` (N s/m): the sources model rotor drag per rotor as a force
``-k w_i v`` (RotorS ``rotorDragCoefficient``, RotorPy ``k_d``, ``k_z``); at hover the four
rotors give the linear drag ``kappa = 4 k w_hover`` of the model's eq. (3).
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Callable
from typing import TYPE_CHECKING

from ..errors import ConfigError

if TYPE_CHECKING:
    from ..params import QuadrotorParams


def _hover_speed(m: float, g: float, b: float) -> float:
    return math.sqrt(m * g / (4.0 * b))


def paper() -> QuadrotorParams:
    """The paper's vehicle, Table IV (plus frame, l = 0.5 m, m = 1.1 kg); the library's default.

    Examples
    --------
    >>> import fuzzysmc as fs
    >>> fs.vehicles.paper() == fs.QuadrotorParams()
    True
    """
    from ..params import QuadrotorParams

    return QuadrotorParams()


def crazyflie() -> QuadrotorParams:
    """Bitcraze Crazyflie 2.x, X frame, 30 g: RotorPy's ``crazyflie_params.py`` (after
    Foerster 2015, "System identification of the Crazyflie 2.0 nano quadrocopter", ETH Zurich):
    ``m = 0.030 kg``, ``I = (1.43, 1.43, 2.89) 1e-5 kg m^2``, arm 0.043 m, ``k_eta = 2.3e-8``,
    ``k_m = 7.8e-10``, rotor speed 0..2500 rad/s (thrust-to-weight 1.95), rotor drag
    ``k_d = 1.02506e-6``, ``k_z = 7.553e-7`` kg/rad.

    Examples
    --------
    >>> import fuzzysmc as fs
    >>> cf = fs.vehicles.crazyflie()
    >>> cf.frame, round(cf.thrust_to_weight, 2)
    ('x', 1.95)
    """
    from ..params import QuadrotorParams

    m, g, b = 0.030, 9.81, 2.3e-8
    w_h = _hover_speed(m, g, b)
    return QuadrotorParams(b=b, d=7.8e-10, m=m, l=0.043, Jr=0.0, Ix=1.43e-5, Iy=1.43e-5,
                           Iz=2.89e-5, g=g, kappa1=4.0 * 1.02506e-6 * w_h,
                           kappa2=4.0 * 1.02506e-6 * w_h, kappa3=4.0 * 7.553e-7 * w_h,
                           kappa4=0.0, kappa5=0.0, kappa6=0.0, w_min=0.0, w_max=2500.0,
                           frame="x")


def hummingbird() -> QuadrotorParams:
    """AscTec Hummingbird-class, plus frame, 0.68 kg: RotorS ``hummingbird.xacro``
    (ethz-asl/rotors_simulator): ``m = 0.68 kg``, ``I = (0.007, 0.007, 0.012) kg m^2``, arm
    0.17 m, motor constant 8.54858e-6 N s^2, moment constant 0.016 m (``d = 0.016 b``), rotor
    speed 0..838 rad/s (thrust-to-weight 3.6), rotor drag coefficient 8.06428e-5 (in-plane
    only: ``kappa3 = 0``).

    Examples
    --------
    >>> import fuzzysmc as fs
    >>> round(fs.vehicles.hummingbird().thrust_to_weight, 2)
    3.6
    """
    from ..params import QuadrotorParams

    m, g, b = 0.68, 9.81, 8.54858e-6
    kappa = 4.0 * 8.06428e-5 * _hover_speed(m, g, b)
    return QuadrotorParams(b=b, d=0.016 * b, m=m, l=0.17, Jr=0.0, Ix=0.007, Iy=0.007,
                           Iz=0.012, g=g, kappa1=kappa, kappa2=kappa, kappa3=0.0, kappa4=0.0,
                           kappa5=0.0, kappa6=0.0, w_min=0.0, w_max=838.0, frame="plus")


def iris() -> QuadrotorParams:
    """3DR Iris, the F450/550-class quadrotor of PX4's Gazebo simulation (PX4-SITL_gazebo
    ``models/iris/iris.sdf``): ``m = 1.5 kg``, ``I = (0.029125, 0.029125, 0.055225) kg m^2``,
    a wide X (front rotors at (0.13, -+0.22) m, rear at (-0.13, -+0.20) m: a ``"custom"``
    layout), motor constant 5.84e-6, moment constant 0.06 m, rotor speed 0..1100 rad/s
    (thrust-to-weight 1.92), rotor drag coefficient 1.75e-4 (in-plane: ``kappa3 = 0``).

    Examples
    --------
    >>> import fuzzysmc as fs
    >>> v = fs.vehicles.iris()
    >>> v.frame, len(v.rotors), round(v.thrust_to_weight, 2)
    ('custom', 4, 1.92)
    """
    from ..params import QuadrotorParams
    from .geometry import Rotor

    m, g, b = 1.5, 9.81, 5.84e-6
    d = 0.06 * b
    w_max = 1100.0
    # Ring order front right, back right, back left, front left; PX4's spins (front right and
    # back left counter-clockwise).
    rotors = tuple(Rotor(x, y, s, b, d, 0.0, w_max) for x, y, s in (
        (0.13, -0.22, -1), (-0.13, -0.20, 1), (-0.13, 0.20, -1), (0.13, 0.22, 1)))
    kappa = 4.0 * 1.75e-4 * _hover_speed(m, g, b)
    return QuadrotorParams(b=b, d=d, m=m, l=math.hypot(0.13, 0.21), Jr=0.0, Ix=0.029125,
                           Iy=0.029125, Iz=0.055225, g=g, kappa1=kappa, kappa2=kappa,
                           kappa3=0.0, kappa4=0.0, kappa5=0.0, kappa6=0.0, w_min=0.0,
                           w_max=w_max, frame="custom", rotors=rotors)


#: The presets by name (``vehicle = "<name>"`` in TOML, campaign factor ``vehicle``).
PRESETS: dict[str, Callable[[], QuadrotorParams]] = {
    "paper": paper, "crazyflie": crazyflie, "hummingbird": hummingbird, "iris": iris}


def preset(name: object) -> QuadrotorParams:
    """The preset called ``name``; a :class:`ConfigError` naming the known ones otherwise."""
    if not isinstance(name, str) or name not in PRESETS:
        close = difflib.get_close_matches(str(name), list(PRESETS), n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise ConfigError(f"vehicle = {name!r}: unknown vehicle preset (known: "
                          f"{', '.join(PRESETS)}){hint}")
    return PRESETS[name]()
