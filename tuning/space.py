"""The search space of a study: controller parameter keys and their ranges, from a TOML file.

```toml
[space]
"admittance.damping" = { low = 40.0, high = 200.0, log = true }
"tare_readings" = { low = 500, high = 2000, step = 100 }   # an integer parameter
"weights" = { choices = ["operator_base", "shared_base"] }

[objective]            # optional: the single objective's weights (tuning.scoring)
force_rmse_n = 1.0
```

Every range is checked against the controller's own validation before any run: both ends (and
every choice) must be values ``controller.params.with_overrides`` accepts, so the study never
proposes a value the controller would refuse. The controller's checks are intervals, so a range
whose ends pass lies inside the allowed one. A start-only key (``controller.params.START_ONLY``:
the deadman, the force limit, the speed bounds, the control period) is refused: those are safety
limits a running controller never takes, and a tuned ``best.toml`` must load live.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
import typing
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import optuna

from controller.errors import ParameterError
from controller.params import ControllerParams, start_only_keys, with_overrides
from transport.wire.toml_bounds import toml_problem
from tuning.errors import TuningError
from tuning.scoring import check_weights

SPEC_KEYS = ("low", "high", "log", "step", "choices")


@dataclass(frozen=True, slots=True)
class Dimension:
    """One tuned parameter.

    Attributes:
        key: dotted controller parameter key (``admittance.damping``).
        kind: ``float``, ``int`` or ``choice``.
        low, high: the range's ends, both included (numbers only).
        log: sampled on a log scale.
        step: grid of the values (None: continuous, or 1 for an integer).
        choices: the values of a ``choice`` dimension.
    """

    key: str
    kind: str
    low: float | int | None = None
    high: float | int | None = None
    log: bool = False
    step: float | int | None = None
    choices: tuple[Any, ...] = ()

    def suggest(self, trial: optuna.Trial) -> Any:
        """The trial's value of this parameter."""
        if self.kind == "choice":
            return trial.suggest_categorical(self.key, list(self.choices))
        if self.kind == "int":
            assert isinstance(self.low, int) and isinstance(self.high, int)
            return trial.suggest_int(
                self.key, self.low, self.high, step=int(self.step or 1), log=self.log
            )
        assert self.low is not None and self.high is not None
        return trial.suggest_float(
            self.key, float(self.low), float(self.high), step=self.step, log=self.log
        )

    def describe(self) -> str:
        """The range as written in a report: ``[40, 200] log``, ``one of [...]``."""
        if self.kind == "choice":
            return f"one of {list(self.choices)}"
        text = f"[{self.low}, {self.high}]"
        return text + (" log" if self.log else "") + (f" step {self.step}" if self.step else "")


@dataclass(frozen=True, slots=True)
class Space:
    """A study's search space and the single objective's weights.

    Attributes:
        dimensions: the tuned parameters, in the file's order.
        weights: metric name -> weight of the single objective (``tuning.scoring``).
        path: the file it came from.
    """

    dimensions: tuple[Dimension, ...]
    weights: dict[str, float]
    path: Path

    @property
    def keys(self) -> list[str]:
        return [d.key for d in self.dimensions]

    def suggest(self, trial: optuna.Trial) -> dict[str, Any]:
        """The trial's parameters: dotted key -> value."""
        return {d.key: d.suggest(trial) for d in self.dimensions}

    def describe(self) -> dict[str, str]:
        """Key -> its range as written in a report (and in the study's record)."""
        return {d.key: d.describe() for d in self.dimensions}

    def check_against(self, base: ControllerParams, where: str) -> None:
        """Refuses a range end or choice that ``base`` with it would not validate.

        Args:
            base: the parameters the trial's values are applied over (a scenario's).
            where: what ``base`` is, for the message (``the controller's defaults``).
        """
        for d in self.dimensions:
            ends = list(d.choices) if d.kind == "choice" else [d.low, d.high]
            for name, value in zip(_end_names(d, ends), ends, strict=True):
                try:
                    with_overrides(base, {d.key: value})
                except ParameterError as exc:
                    raise TuningError(
                        f'space "{d.key}": {name} = {value!r} is outside what the controller '
                        f"allows (over {where}): {exc}"
                    ) from None
        numbers = [d for d in self.dimensions if d.kind != "choice"]
        for name in ("low", "high"):  # the ends together: a check across two tuned keys
            corner = {d.key: getattr(d, name) for d in numbers}
            try:
                with_overrides(base, corner)
            except ParameterError as exc:
                raise TuningError(
                    f"space: every {name} together is refused by the controller (over {where}):"
                    f" {exc}; narrow the ranges of the keys it names"
                ) from None


def _end_names(d: Dimension, ends: list[Any]) -> list[str]:
    return [f"choices[{i}]" for i in range(len(ends))] if d.kind == "choice" else ["low", "high"]


def load_space(path: str | Path) -> Space:
    """Reads and checks a space file (module docstring) against the controller's defaults.

    Raises:
        TuningError: unreadable file, bad TOML, an unknown or start-only key, a bad range, or a
            range outside the controller's; the message names the key and what is allowed.
    """
    path = Path(path)
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise TuningError(f"cannot read the space {path}: {exc}") from None
    if problem := toml_problem(text):
        raise TuningError(f"space {path}: {problem}")
    try:
        table = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise TuningError(f"space {path}: not valid TOML: {exc}") from None
    unknown = set(table) - {"space", "objective"}
    if unknown:
        raise TuningError(
            f"space {path}: unknown section(s) {sorted(unknown)}; allowed [space], [objective]"
        )
    raw = table.get("space")
    if not isinstance(raw, dict) or not raw:
        raise TuningError(f"space {path}: needs a [space] table of at least one parameter")
    specs = _flatten_specs(raw, "")
    dimensions = tuple(_dimension(key, spec) for key, spec in specs.items())
    weights = check_weights(table.get("objective", {}), f"space {path}: [objective]")
    space = Space(dimensions, weights, path)
    space.check_against(ControllerParams(), "the controller's defaults")
    return space


def _flatten_specs(raw: dict[str, Any], prefix: str) -> dict[str, dict[str, Any]]:
    """Dotted key -> its range table; ``admittance.damping = {...}`` (a nested table in TOML)
    and ``"admittance.damping" = {...}`` mean the same."""
    out: dict[str, dict[str, Any]] = {}
    for key, value in raw.items():
        dotted = f"{prefix}{key}"
        if not isinstance(value, dict):
            raise TuningError(
                f'space "{dotted}" = {value!r}: expected a range table such as '
                "{ low = 40.0, high = 200.0 } or { choices = [...] }"
            )
        if set(value) & set(SPEC_KEYS) or not value:
            out[dotted] = value
        else:
            out.update(_flatten_specs(value, f"{dotted}."))
    return out


def _dimension(key: str, spec: dict[str, Any]) -> Dimension:
    if start_only_keys([key]):
        raise TuningError(
            f'space "{key}": a safety limit set at start only (controller.params.START_ONLY), '
            "never tuned: a tuned parameter file must load into a running controller"
        )
    hint = leaf_type(key)
    extra = set(spec) - set(SPEC_KEYS)
    if extra:
        raise TuningError(f'space "{key}": unknown field(s) {sorted(extra)}; allowed {SPEC_KEYS}')
    if "choices" in spec:
        return _choice(key, spec)
    if hint not in (int, float):
        raise TuningError(
            f'space "{key}": not a number ({_type_name(hint)}); give it as '
            "{ choices = [...] } of the values to try"
        )
    low, high = spec.get("low"), spec.get("high")
    is_int = hint is int
    for name, value in (("low", low), ("high", high)):
        if not _is_number(value, integer=is_int):
            wanted = "an integer" if is_int else "a finite number"
            raise TuningError(f'space "{key}": {name} = {value!r}: expected {wanted}')
    assert low is not None and high is not None
    if not low < high:
        raise TuningError(f'space "{key}": low = {low} must be below high = {high}')
    log = spec.get("log", False)
    if not isinstance(log, bool):
        raise TuningError(f'space "{key}": log = {log!r}: expected true or false')
    if log and low <= 0:
        raise TuningError(f'space "{key}": log = true needs low > 0, got low = {low}')
    step = spec.get("step")
    if step is not None:
        if not _is_number(step, integer=is_int) or step <= 0:
            raise TuningError(f'space "{key}": step = {step!r}: expected a number > 0')
        if log:
            raise TuningError(f'space "{key}": log and step together are not allowed')
    if is_int:
        return Dimension(key, "int", int(low), int(high), log, step)
    return Dimension(key, "float", float(low), float(high), log, None if step is None else step)


def _choice(key: str, spec: dict[str, Any]) -> Dimension:
    if set(spec) != {"choices"}:
        raise TuningError(f'space "{key}": choices takes no other field (low, high, log, step)')
    choices = spec["choices"]
    if not isinstance(choices, list) or len(choices) < 2:
        raise TuningError(f'space "{key}": choices = {choices!r}: expected two or more values')
    for value in choices:
        if isinstance(value, list | dict):
            raise TuningError(
                f'space "{key}": choice {value!r}: expected a number, true/false or a string '
                "(a list parameter can be chosen by its preset name, e.g. weights)"
            )
    if len(set(map(repr, choices))) != len(choices):
        raise TuningError(f'space "{key}": choices = {choices!r} repeats a value')
    return Dimension(key, "choice", choices=tuple(choices))


def leaf_type(key: str) -> Any:
    """The type of a dotted controller parameter (``float``, ``int``, ``bool``, ...).

    Raises:
        TuningError: an unknown key, naming the parameters allowed where it went wrong.
    """
    cls: Any = ControllerParams
    parts = key.split(".")
    for i, part in enumerate(parts):
        fields = {f.name for f in dataclasses.fields(cls)}
        if part not in fields:
            where = ".".join(parts[:i])
            section = f" of {where}" if where else ""
            raise TuningError(
                f'space "{key}": unknown parameter {part!r}{section}; allowed '
                f"{', '.join(sorted(fields))}"
            )
        hint = typing.get_type_hints(cls)[part]
        if i == len(parts) - 1:
            return hint
        if not dataclasses.is_dataclass(hint):
            raise TuningError(f'space "{key}": {".".join(parts[: i + 1])} has no sub-parameters')
        cls = hint
    raise AssertionError("unreachable")


def _is_number(value: Any, integer: bool) -> bool:
    if isinstance(value, bool):
        return False
    if integer:
        return isinstance(value, int)
    return isinstance(value, int | float) and math.isfinite(value)


def _type_name(hint: Any) -> str:
    if typing.get_origin(hint) is tuple:
        return "a list"
    return getattr(hint, "__name__", str(hint))
