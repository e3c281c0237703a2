"""All controller parameters in one typed, validated tree, dotted-key overrides of it, and
parameter files."""

from __future__ import annotations

import dataclasses
import math
import tomllib
import types
import typing
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from controller.admittance import AdmittanceParams
from controller.alignment import AlignmentParams
from controller.base_shaping import BaseShapingParams
from controller.bias_observer import BiasObserverParams
from controller.deadman import StopParams, stop_time_problems
from controller.description import FT_FORCE_RANGE
from controller.dexterity import DexterityParams
from controller.errors import ParameterError
from controller.joint_limits import JointLimitParams
from controller.modes import ContactParams
from controller.redundancy import W_OPERATOR_BASE, W_SHARED_BASE, DampingParams

WEIGHT_PRESETS = {"operator_base": W_OPERATOR_BASE, "shared_base": W_SHARED_BASE}


MAX_PARAMS_BYTES = 1 << 20  # a parameter file is a few hundred bytes

# Safety limits: set at start (a parameter file, a scenario), never while the controller runs,
# so that no message can loosen the deadman, its stop, the force limit or a speed bound; and the
# control period, which is the robot's. The deadman's stop time (``controller.deadman``) is
# checked on these alone, so no running change can break it.
START_ONLY = (
    "dt",
    # the deadman and its stop
    "operator_timeout",
    "operator_lost_after",
    "stop.deceleration",
    "stop.yaw_deceleration",
    # the force limit
    "contact.force_limit",
    # every maximum speed
    "tool_max_speed",
    "base.max_velocity",
    "contact.approach_speed",
    "contact.retract_speed",
    "admittance.max_speed",
    "alignment.max_rate",
)


def start_only_keys(keys: Iterable[str] | Mapping[str, Any]) -> list[str]:
    """The dotted keys among ``keys`` that only a start may set (``START_ONLY``).

    Given the overrides themselves (a mapping), a table value counts with its sub-keys:
    ``{"contact": {"force_limit": 200.0}}`` names ``contact.force_limit``, as
    ``with_overrides`` would apply it.
    """
    names = _flatten(dict(keys)) if isinstance(keys, Mapping) else keys
    return [k for k in names if any(k == p or k.startswith(p + ".") for p in START_ONLY)]


@dataclass(frozen=True, slots=True)
class ControllerParams:
    """The surface tracker's parameters.

    Attributes:
        dt: control period [s] (500 Hz on the UR e-Series).
        force_setpoint: desired pressing force [N], a positive magnitude.
        weights: diagonal of W (9,): base x, y, yaw then the six arm joints. Eq. (11) by default.
        null_space_gain: α of eq. (5).
        task_dims: 6 (the paper's task, φ_z held) or 5 (φ_z left to the null space, which then
            raises the arm's manipulability).
        manipulability_gain: null-space gain of the manipulability gradient (task_dims 5) [-].
        manipulability_warn: arm manipulability |det J_arm| below which the workspace-edge flag
            is raised [-].
        tool_max_speed: bound on the tangential tool speed [m/s].
        tool_acceleration: tangential acceleration limit of the tool command [m/s²]; mode
            switches and the operator's changes go through it, so the command never jumps. The
            deadman's stop does not: it decelerates at ``stop.deceleration``.
        operator_timeout: operator input older than this is stale (deadman) [s]: the base and
            the tool stop at the ``stop`` decelerations, an approach and a trajectory pause.
        operator_lost_after: operator input older than this, and no request since, means the
            operator is gone [s]: an approach is given up (idle), a contact is left (retract);
            ``controller.modes``. Longer than ``operator_timeout``.
        odometry_gain: K_p of eq. (7) on the tangential position error measured from odometry
            [1/s]; 0 turns the feedback off.
        odometry_velocity_feedback: feed the measured base velocity error forward into the
            tangential rows of the primary task (the velocity form of eq. 7).
        force_cutoff_hz: first-order low-pass on the pressing force before the admittance and
            the mode machine [Hz]; the UR5e's sensor noise (σ ≈ 1.75 N) would otherwise fake
            contacts and feed the admittance.
        tare_readings: F/T readings a tare averages into the sensor bias (1000 = 2 s at
            500 Hz); the bias keeps σ/√N of the sensor noise (``ControlLoop.submit_tare``).
        dexterity: the dexterity assistant (reach, joint-limit margin, suggested base
            direction, optional assist); ``controller.dexterity``.
        bias_observer: the in-contact observer of the F/T sensor's lateral force drift;
            ``controller.bias_observer``.
        stop: the deadman's stop decelerations; ``controller.deadman``, which bounds the stop
            time (every maximum speed over its deceleration, ``deadman.STOP_WITHIN``).
    """

    dt: float = 0.002
    force_setpoint: float = 25.0
    weights: tuple[float, ...] = W_OPERATOR_BASE
    null_space_gain: float = 1.0
    task_dims: int = 6
    manipulability_gain: float = 5.0
    manipulability_warn: float = 0.004
    tool_max_speed: float = 0.15
    tool_acceleration: float = 0.5
    operator_timeout: float = 0.2
    operator_lost_after: float = 1.0
    odometry_gain: float = 2.0
    odometry_velocity_feedback: bool = False
    force_cutoff_hz: float = 30.0
    tare_readings: int = 1000
    damping: DampingParams = field(default_factory=DampingParams)
    admittance: AdmittanceParams = field(default_factory=AdmittanceParams)
    alignment: AlignmentParams = field(default_factory=AlignmentParams)
    base: BaseShapingParams = field(default_factory=BaseShapingParams)
    joint_limits: JointLimitParams = field(default_factory=JointLimitParams)
    contact: ContactParams = field(default_factory=ContactParams)
    dexterity: DexterityParams = field(default_factory=DexterityParams)
    bias_observer: BiasObserverParams = field(default_factory=BiasObserverParams)
    stop: StopParams = field(default_factory=StopParams)

    def __post_init__(self) -> None:
        if not 0.0005 <= self.dt <= 0.05:
            raise ParameterError(f"dt = {self.dt} s: allowed [0.0005, 0.05]")
        if not 0.0 < self.force_setpoint <= FT_FORCE_RANGE:
            raise ParameterError(
                f"force_setpoint = {self.force_setpoint} N: allowed (0, {FT_FORCE_RANGE}] (a"
                f" positive magnitude; the UR5e's sensor range is {FT_FORCE_RANGE} N)"
            )
        if self.force_setpoint >= self.contact.force_limit:
            raise ParameterError(
                f"force_setpoint = {self.force_setpoint} N must stay below contact.force_limit ="
                f" {self.contact.force_limit} N"
            )
        if len(self.weights) != 9 or not all(
            math.isfinite(w) and 0.0 < w <= 1e12 for w in self.weights
        ):
            raise ParameterError(
                f"weights = {self.weights}: allowed 9 finite values in (0, 1e12] "
                f"or a preset name {sorted(WEIGHT_PRESETS)}"
            )
        if not 0.0 <= self.null_space_gain <= 1.0:
            raise ParameterError(f"null_space_gain = {self.null_space_gain}: allowed [0, 1]")
        if (
            isinstance(self.tare_readings, bool)
            or not isinstance(self.tare_readings, int)
            or not 1 <= self.tare_readings <= 25000
        ):
            raise ParameterError(
                f"tare_readings = {self.tare_readings!r}: allowed an integer in [1, 25000]"
            )
        if self.task_dims not in (5, 6):
            raise ParameterError(f"task_dims = {self.task_dims}: allowed 5 or 6")
        checks = {
            "manipulability_gain": (0.0, 100.0),
            "manipulability_warn": (0.0, 1.0),
            "tool_max_speed": (0.0, 0.5),
            "tool_acceleration": (0.01, 10.0),
            "operator_timeout": (0.01, 5.0),
            "odometry_gain": (0.0, 50.0),
            "force_cutoff_hz": (1.0, 250.0),
        }
        for name, (lo, hi) in checks.items():
            v = getattr(self, name)
            if not (math.isfinite(v) and lo <= v <= hi):
                raise ParameterError(f"{name} = {v}: allowed [{lo}, {hi}]")
        if not (
            math.isfinite(self.operator_lost_after)
            and self.operator_timeout < self.operator_lost_after <= 10.0
        ):
            raise ParameterError(
                f"operator_lost_after = {self.operator_lost_after} s: allowed (operator_timeout ="
                f" {self.operator_timeout}, 10]"
            )
        if problems := stop_time_problems(
            self.stop, self.base.max_velocity, self.tool_max_speed, self.dt
        ):
            raise ParameterError("; ".join(problems))


def with_overrides(params: Any, overrides: dict[str, Any], _prefix: str = "") -> Any:
    """A copy of a (nested) parameter dataclass with dotted keys changed and validated.

    ``with_overrides(p, {"admittance.mass": 1.0, "weights": "shared_base"})``. Unknown keys and
    values of the wrong type are refused with a ParameterError naming the key. A table given
    for a section (``{"base": {"normal_speed_limit": 0.01}}``) changes only the keys it names,
    as their dotted keys would: the rest of the section stays as it is, never its defaults (a
    running change could otherwise put back a speed bound set at start).
    """
    nested: dict[str, dict[str, Any]] = {}
    direct: dict[str, Any] = {}
    fields = {f.name: f for f in dataclasses.fields(params)}
    hints = typing.get_type_hints(type(params))
    for key, value in overrides.items():
        head, _, rest = key.partition(".")
        if head not in fields:
            raise ParameterError(
                f"unknown parameter {_prefix + head!r}: allowed {', '.join(sorted(fields))}"
            )
        if rest:
            nested.setdefault(head, {})[rest] = value
        elif isinstance(value, dict) and dataclasses.is_dataclass(getattr(params, head)):
            nested.setdefault(head, {}).update(_flatten(value))
        else:
            direct[head] = _coerce(f"{_prefix}{head}", value, hints[head])
    for head, sub in nested.items():
        current = getattr(params, head)
        if not dataclasses.is_dataclass(current):
            raise ParameterError(f"{_prefix}{head} has no sub-parameters")
        direct[head] = with_overrides(current, sub, f"{_prefix}{head}.")
    # Each dataclass validates itself and names its fields with their section.
    return dataclasses.replace(params, **direct)


def _coerce(key: str, value: Any, hint: Any) -> Any:
    if key.endswith("weights") and isinstance(value, str):
        if value not in WEIGHT_PRESETS:
            raise ParameterError(f"{key} = {value!r}: allowed presets {sorted(WEIGHT_PRESETS)}")
        return WEIGHT_PRESETS[value]
    origin = typing.get_origin(hint)
    if dataclasses.is_dataclass(hint):
        if not isinstance(value, dict):
            raise ParameterError(f"{key}: expected a table of sub-parameters, got {value!r}")
        return with_overrides(typing.cast(Any, hint)(), value, f"{key}.")
    if origin is tuple:
        if not isinstance(value, list | tuple) or not all(
            isinstance(v, int | float) and not isinstance(v, bool) for v in value
        ):
            raise ParameterError(f"{key} = {value!r}: expected a list of numbers")
        return tuple(float(v) for v in value)
    if hint is bool:
        if not isinstance(value, bool):
            raise ParameterError(f"{key} = {value!r}: expected true or false")
        return value
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ParameterError(f"{key} = {value!r}: expected an integer")
        return value
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ParameterError(f"{key} = {value!r}: expected a number")
        return float(value)
    if hint is str or isinstance(hint, types.UnionType):
        if not isinstance(value, str):
            raise ParameterError(f"{key} = {value!r}: expected a string")
        return value
    return value


def from_dict(table: dict[str, Any]) -> ControllerParams:
    """ControllerParams from a nested table (a scenario's [controller] section)."""
    return with_overrides(ControllerParams(), _flatten(table))


def load_params_file(path: str | Path, base: ControllerParams) -> ControllerParams:
    """``base`` with the parameters of a TOML file applied.

    The file holds parameter keys at its top level (``force_setpoint = 20.0``, an
    ``[admittance]`` table ...) or under a ``[controller]`` table, as a scenario does.

    Raises:
        ParameterError: unreadable file, invalid TOML, unknown key or value out of range (the
            message names it).
    """
    path = Path(path)
    try:
        size = path.stat().st_size
        if size > MAX_PARAMS_BYTES:
            raise ParameterError(
                f"parameters {path}: {size} bytes, allowed at most {MAX_PARAMS_BYTES}"
            )
        table = tomllib.loads(path.read_text())
    except OSError as exc:
        raise ParameterError(f"cannot read parameters {path}: {exc.strerror}") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ParameterError(f"{path}: not valid TOML: {exc}") from None
    except RecursionError:
        raise ParameterError(f"{path}: TOML nested too deep for a parameter file") from None
    if set(table) == {"controller"} and isinstance(table["controller"], dict):
        table = table["controller"]
    try:
        return with_overrides(base, _flatten(table))
    except ParameterError as exc:
        raise ParameterError(f"{path}: {exc}") from None


def _flatten(table: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    flat: dict[str, Any] = {}
    for key, value in table.items():
        if isinstance(value, dict):
            flat.update(_flatten(value, f"{prefix}{key}."))
        else:
            flat[f"{prefix}{key}"] = value
    return flat
