"""Plants beyond the paper's reduced model: a rigid body with attitude quaternion, rotor
dynamics and faults, sensors, wind and turbulence. Each is a compiled kernel that the simulator
composes; every effect is off by default, so the paper's flight is unchanged.

Modules: :mod:`.rigid_body` (Newton-Euler with body rates and a unit quaternion, and the
conversions to the paper's Euler-angle state), :mod:`.rotors` (thrust and drag torque of each
rotor, first-order motor lag with a rate limit, loss of effectiveness and stuck rotors),
:mod:`.sensors` (noise, bias, delay, quantisation), :mod:`.wind` (constant wind, 1-cosine gusts,
Dryden turbulence).
"""
