"""QuadrotorParams: Table IV defaults, derived quantities and validation naming the field."""

from __future__ import annotations

import math

import pytest

from fuzzysmc import ConfigError, QuadrotorParams
from fuzzysmc.mixer import mixer_coefficients
from fuzzysmc.model import model_coefficients


def test_table_iv_defaults_and_derived_values():
    p = QuadrotorParams()
    assert (p.b, p.d, p.m, p.l, p.Jr) == (2.984e-5, 3.30e-7, 1.1, 0.50, 2.8385e-5)
    assert (p.Ix, p.Iy, p.Iz, p.g) == (0.005, 0.005, 0.010, 9.81)
    assert 4 * p.b * p.hover_rotor_speed**2 == pytest.approx(p.m * p.g, rel=1e-15)
    assert p.thrust_to_weight == pytest.approx(4.0, rel=1e-12)
    assert p.w_max == pytest.approx(601.4, abs=0.1)


def test_kernel_coefficients_by_name():
    p = QuadrotorParams(m=1.3, gyro_pitch="paper", ground=False, Ix=0.004)
    c = model_coefficients(p)
    assert c.inv_m == 1.0 / 1.3 and c.b3 == 1.0 / 0.010 and c.b1 == 1.0 / 0.004
    assert c.a6 == -p.Jr / p.Iy and not c.ground and c.physical_friction
    assert c.a1 == (p.Iy - p.Iz) / p.Ix and c.a7 == (p.Ix - p.Iy) / p.Iz
    assert model_coefficients(p, ground=True).ground
    mc = mixer_coefficients(QuadrotorParams().unlimited())
    assert math.isinf(mc.s_max) and not mc.rotor_limits and mc.priority
    assert not mixer_coefficients(QuadrotorParams(allocation="clip")).priority


def test_dict_round_trip_including_inf():
    p = QuadrotorParams(kappa3=0.0).unlimited()
    assert QuadrotorParams.from_dict(p.to_dict()) == p


@pytest.mark.parametrize("field,value", [
    ("m", 0.0), ("m", -1.0), ("Ix", -0.005), ("b", math.nan), ("g", math.inf),
    ("kappa1", -1e-4), ("kappa4", math.nan), ("Jr", math.inf), ("w_min", -1.0),
    ("w_max", 0.0), ("w_max", math.nan), ("l", "0.5"), ("d", True),
])
def test_invalid_number_rejected_with_field_named(field, value):
    with pytest.raises(ConfigError, match=rf"QuadrotorParams\.{field} = "):
        QuadrotorParams(**{field: value})


def test_w_min_above_w_max_rejected():
    with pytest.raises(ConfigError, match=r"w_min = 700.0.*w_max"):
        QuadrotorParams(w_min=700.0)


def test_w_max_that_cannot_lift_rejected():
    with pytest.raises(ConfigError, match=r"QuadrotorParams\.w_max = 200"):
        QuadrotorParams(w_max=200.0)


@pytest.mark.parametrize("field,value", [("rotor_limits", 1), ("ground", "yes"),
                                         ("gyro_pitch", "up"), ("friction", "viscous")])
def test_bools_and_choices_rejected(field, value):
    with pytest.raises(ConfigError, match=rf"QuadrotorParams\.{field}"):
        QuadrotorParams(**{field: value})


def test_unknown_key_rejected_by_name():
    with pytest.raises(ConfigError, match=r"QuadrotorParams\.mass: unknown field"):
        QuadrotorParams.from_dict({"mass": 1.0})


def test_frozen_and_replace_validates():
    p = QuadrotorParams()
    with pytest.raises(AttributeError):
        p.m = 2.0  # type: ignore[misc]
    with pytest.raises(ConfigError, match="Iy"):
        p.replace(Iy=-1.0)
    assert p.scaled(mass=1.2, inertia=0.5).Iz == pytest.approx(0.005)
