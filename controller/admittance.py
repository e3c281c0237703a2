"""Normal-axis force control: the mass-damper admittance of paper eq. (9).

    M_d z̈ + B_d ż = ΔF,   ΔF = F_d − F

with F the measured pressing force (a positive magnitude, see ``controller.wrench``) and F_d the
setpoint. ż is the tool velocity along its own z axis (toward the surface): pressing too little
drives the tool in, pressing too hard backs it out. At rest (ż = 0) the force equals the setpoint.
"""

from __future__ import annotations

from dataclasses import dataclass

from controller.errors import ParameterError
from controller.scalar import clamp


@dataclass(frozen=True, slots=True)
class AdmittanceParams:
    """Attributes:
    mass: virtual mass M_d [kg].
    damping: virtual damping B_d [N·s/m].
    max_speed: bound on ż [m/s] (a safety clamp; it should not act in normal contact).
    """

    mass: float = 0.7
    damping: float = 90.0
    max_speed: float = 0.05

    def __post_init__(self) -> None:
        if not 0.01 <= self.mass <= 100.0:
            raise ParameterError(f"admittance.mass = {self.mass} kg must be in [0.01, 100]")
        if not 1.0 <= self.damping <= 10000.0:
            raise ParameterError(f"admittance.damping = {self.damping} N·s/m must be in [1, 10000]")
        if not 0.0 < self.max_speed <= 0.5:
            raise ParameterError(f"admittance.max_speed = {self.max_speed} m/s must be in (0, 0.5]")


def admittance_step(
    z_dot: float, force: float, force_setpoint: float, params: AdmittanceParams, dt: float
) -> float:
    """One step of (9), semi-implicit in the damping so it is stable for any dt.

    Args:
        z_dot: current admittance velocity along tool z [m/s].
        force: measured pressing force [N] (positive when pressing).
        force_setpoint: desired pressing force F_d [N] (positive).
        params: M_d, B_d and the speed bound.
        dt: control period [s].

    Returns:
        The next ż [m/s].
    """
    m, b = params.mass, params.damping
    z_dot = (m * z_dot + dt * (force_setpoint - force)) / (m + dt * b)
    return clamp(z_dot, -params.max_speed, params.max_speed)
