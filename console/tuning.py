"""The console's "Tuning" panel: a few controller parameters, changed live.

The inputs are filled from the RobotDescription's parameters (``params_toml``). "Apply" sends
one ParameterChange (``cmd/params``) with the dotted keys whose value differs from the
parameters last read (``admittance.mass = 1.2``, ``weights = "shared_base"``, ...); the
controller checks the whole change and accepts or refuses it all (it needs this console to
hold the lease). The panel shows ``accepted`` or the controller's reason, and after an accepted
change reads the description again so the inputs show what is in force.

"Load" sends a whole parameter file, e.g. the ``best.toml`` of ``omnisurf tune``: a path on the
console's machine (the text field) or a file uploaded from the browser. The file's keys (at
its top level or under ``[controller]``, nested tables as dotted keys) go as one
ParameterChange through the same path as "Apply", so the controller validates them as it
validates any change: all accepted, or all refused with its reason (a value out of range, a
safety limit that only a start may set). The console only checks that the file is TOML.

While a replay is shown the panel is locked: its inputs stay disabled even when the parameters
arrive (or are read again) meanwhile, and are enabled once the replay is gone. The replay panel
(``console.replay_panel``) disables every input among the panel's attributes; one of them is the
panel's ``lock`` (a ``LockSwitch``), so that the panel knows.
"""

from __future__ import annotations

import logging
import threading
import tomllib
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import viser

from console.link import ControllerLink, Reply
from transport.wire.toml_bounds import toml_problem

log = logging.getLogger(__name__)


@dataclass(frozen=True, slots=True)
class Field:
    """One number input: dotted parameter key, element of a list value (or None), label, step."""

    key: str
    element: int | None
    label: str
    step: float


FIELDS = (
    Field("admittance.mass", None, "Admittance mass [kg]", 0.05),
    Field("admittance.damping", None, "Admittance damping [N·s/m]", 1.0),
    Field("alignment.gain_ref", None, "Alignment gain_ref [rad/s/N·m]", 0.1),
    Field("base.normal_speed_limit", None, "Base v_zLim [m/s]", 0.005),
    Field("base.acceleration_limit", 0, "Base a_lim x [m/s²]", 0.05),
    Field("base.acceleration_limit", 1, "Base a_lim y [m/s²]", 0.05),
    Field("base.acceleration_limit", 2, "Base a_lim yaw [rad/s²]", 0.05),
    Field("force_setpoint", None, "Force setpoint [N]", 0.5),
    Field("dexterity.assist", None, "Dexterity assist [0-1]", 0.1),
)

WEIGHTS_KEY = "weights"
PRESETS = {  # dropdown option -> the preset name the controller takes
    "operator_base (eq. 11)": "operator_base",
    "shared_base (eq. 12)": "shared_base",
}
CUSTOM = "custom (from the parameters)"  # weights that are neither preset: not sent
PARAMS_FILE_MAX = 1 << 20  # [bytes] a parameter file is a few hundred


def weights_option(weights: Any) -> str:
    """The dropdown option of a weights diagonal: operator_base is [1e8] * 3 + [1] * 6,
    shared_base [100] * 3 + [1] * 6; anything else is custom."""
    try:
        w = [float(x) for x in weights]
    except (TypeError, ValueError):
        return CUSTOM
    if len(w) == 9 and w[3:] == [1.0] * 6:
        if w[:3] == [1e8] * 3:
            return "operator_base (eq. 11)"
        if w[:3] == [100.0] * 3:
            return "shared_base (eq. 12)"
    return CUSTOM


def lookup(table: dict[str, Any], dotted: str) -> Any:
    """``table["a"]["b"]`` for ``"a.b"``; KeyError when absent."""
    value: Any = table
    for part in dotted.split("."):
        value = value[part]
    return value


class LockSwitch:
    """Looks like a viser input (``value``, ``disabled``) to whoever disables a panel's inputs:
    ``disabled = True`` locks the panel, ``False`` unlocks it.

    Args:
        on_change: called with the new locked state when it changes.
    """

    def __init__(self, on_change: Callable[[bool], None]) -> None:
        self._on_change = on_change
        self._locked = False

    @property
    def value(self) -> bool:
        """Locked."""
        return self._locked

    @property
    def disabled(self) -> bool:
        return self._locked

    @disabled.setter
    def disabled(self, locked: bool) -> None:
        if bool(locked) != self._locked:
            self._locked = bool(locked)
            self._on_change(self._locked)


class TuningPanel:
    """The "Tuning" folder of one viser server.

    Args:
        server: the viser server.
        link: the controller link the changes go through.
    """

    def __init__(self, server: viser.ViserServer, link: ControllerLink) -> None:
        self.link = link
        self.params: dict[str, Any] | None = None  # the parameters last read
        self.result = ""
        self._lock = threading.Lock()  # one apply at a time
        self.lock = LockSwitch(self._on_lock)  # held while a replay is shown
        gui = server.gui
        with gui.add_folder("Tuning", expand_by_default=False):
            self.inputs = [gui.add_number(f.label, 0.0, step=f.step, disabled=True) for f in FIELDS]
            self.weights = gui.add_dropdown(
                "W (weights)", [*PRESETS, CUSTOM], initial_value=CUSTOM, disabled=True
            )
            self.apply_button = gui.add_button("Apply", disabled=True)
            self.file_path = gui.add_text(
                "Parameters file", "", disabled=True, hint="A TOML file on the console's machine"
            )
            self.load_button = gui.add_button("Load", disabled=True)
            self.upload_button = gui.add_upload_button(
                "Upload a parameters file", disabled=True, mime_type=".toml"
            )
            self.message = gui.add_markdown("waiting for the controller's parameters")

        @self.apply_button.on_click
        def _(_event: Any) -> None:
            self.apply()

        @self.load_button.on_click
        def _(_event: Any) -> None:
            self.load_file(self.file_path.value)

        @self.upload_button.on_upload
        def _(_event: Any) -> None:
            uploaded = self.upload_button.value
            self.load_bytes(uploaded.content, uploaded.name)

    def input(self, key: str, element: int | None = None) -> Any:
        """The number input of ``key`` (and list ``element``)."""
        for f, handle in zip(FIELDS, self.inputs, strict=True):
            if f.key == key and f.element == element:
                return handle
        raise KeyError(key if element is None else f"{key}[{element}]")

    def set_params(self, params_toml: str) -> None:
        """Fills the inputs from the description's parameters (TOML text)."""
        try:
            if problem := toml_problem(params_toml):
                raise ValueError(problem)
            params = tomllib.loads(params_toml)
            values = [_field_value(params, f) for f in FIELDS]
        except (tomllib.TOMLDecodeError, KeyError, IndexError, TypeError, ValueError) as exc:
            log.warning("console tuning: cannot read the parameters: %s", exc)
            self._show(f"cannot read the controller's parameters: {exc}")
            return
        self.params = params
        for handle, value in zip(self.inputs, values, strict=True):
            handle.value = value  # type: ignore[misc]  # viser 1.1's stub: setter exists at run time
        self.weights.value = weights_option(params.get(WEIGHTS_KEY))  # type: ignore[misc]
        self._enable(not self.locked)
        if not self.result:
            self._show("parameters as in force")

    @property
    def locked(self) -> bool:
        """The inputs must stay disabled: a replay is shown (the lock is held, or the link
        already refuses commands before the replay panel's first update)."""
        return self.lock.disabled or bool(self.link.commands_off)

    def changes(self) -> dict[str, Any]:
        """The dotted-key overrides whose panel value differs from the parameters last read."""
        if self.params is None:
            return {}
        out: dict[str, Any] = {}
        lists: dict[str, list[float]] = {}
        for f, handle in zip(FIELDS, self.inputs, strict=True):
            value = float(handle.value)
            if f.element is None:
                if value != float(lookup(self.params, f.key)):
                    out[f.key] = value
            else:
                current = lists.setdefault(f.key, [float(x) for x in lookup(self.params, f.key)])
                current[f.element] = value
        for key, values in lists.items():
            if values != [float(x) for x in lookup(self.params, key)]:
                out[key] = values
        option = self.weights.value
        if option in PRESETS and option != weights_option(self.params.get(WEIGHTS_KEY)):
            out[WEIGHTS_KEY] = PRESETS[option]
        return out

    def apply(self) -> Reply | None:
        """Sends the changes; shows and returns the outcome (None: nothing to send)."""
        with self._lock:
            overrides = self.changes()
            if not overrides:
                self._show("nothing changed")
                return None
            reply = self.link.send_parameters(overrides)
            said = ", ".join(f"{k} = {v!r}" for k, v in overrides.items())
            if reply.ok:
                self._show(f"**accepted:** {said}")
                description = self.link.fetch_description()
                if description is not None:
                    self.set_params(description.params_toml)
            else:
                self._show(f"**refused:** {reply.reason}")
            log.info("console tuning: %s -> %s", said, "accepted" if reply.ok else reply.reason)
            return reply

    def load_file(self, path: str) -> Reply | None:
        """Sends the parameters of the TOML file at ``path`` (on the console's machine) as one
        change; shows and returns the outcome (None: the file was not sent)."""
        path = path.strip()
        if not path:
            self._show("**not loaded:** give the path of a parameters file")
            return None
        try:
            with open(path, "rb") as f:
                data = f.read(PARAMS_FILE_MAX + 1)
        except OSError as exc:
            self._show(f"**not loaded:** cannot read {path}: {exc.strerror}")
            return None
        return self.load_bytes(data, path)

    def load_bytes(self, data: bytes, name: str) -> Reply | None:
        """Sends a parameter file's content (read or uploaded) as one change (module
        docstring); shows and returns the outcome (None: the file was not sent)."""
        try:
            overrides = file_overrides(data)
        except ValueError as exc:
            self._show(f"**not loaded:** {name}: {exc}")
            log.warning("console tuning: %s not loaded: %s", name, exc)
            return None
        with self._lock:
            reply = self.link.send_parameters(overrides)
            if reply.ok:
                self._show(f"**loaded {name}:** {len(overrides)} parameter(s) accepted")
                description = self.link.fetch_description()
                if description is not None:
                    self.set_params(description.params_toml)
            else:
                self._show(f"**refused {name}:** {reply.reason}")
            log.info("console tuning: %s -> %s", name, "accepted" if reply.ok else reply.reason)
            return reply

    def _on_lock(self, locked: bool) -> None:
        if locked:
            self._enable(False)
        elif self.params is not None and not self.link.commands_off:
            self._enable(True)

    def _enable(self, enabled: bool) -> None:
        handles = (
            *self.inputs,
            self.weights,
            self.apply_button,
            self.file_path,
            self.load_button,
            self.upload_button,
        )
        for handle in handles:
            if handle.disabled == enabled:
                handle.disabled = not enabled

    def _show(self, text: str) -> None:
        self.result = text
        if self.message.content != text:
            self.message.content = text


def file_overrides(data: bytes) -> dict[str, Any]:
    """The dotted-key overrides of a parameter file: its top level, or its ``[controller]``
    table as a scenario has it; nested tables become dotted keys.

    Raises:
        ValueError: not UTF-8, too large, not TOML or no parameter (what is wrong, in words).
    """
    if len(data) > PARAMS_FILE_MAX:
        raise ValueError(f"more than {PARAMS_FILE_MAX} bytes: not a parameter file")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        raise ValueError("not UTF-8 text") from None
    if problem := toml_problem(text):
        raise ValueError(problem)
    try:
        table = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"not valid TOML: {exc}") from None
    if set(table) == {"controller"} and isinstance(table["controller"], dict):
        table = table["controller"]
    overrides = _flatten(table)
    if not overrides:
        raise ValueError("no parameter in it")
    return overrides


def _flatten(table: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    flat: dict[str, Any] = {}
    for key, value in table.items():
        if isinstance(value, dict):
            flat.update(_flatten(value, f"{prefix}{key}."))
        else:
            flat[f"{prefix}{key}"] = value
    return flat


def _field_value(params: dict[str, Any], f: Field) -> float:
    value = lookup(params, f.key)
    if f.element is not None:
        value = value[f.element]
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise TypeError(f"{f.key} = {value!r}: expected a number")
    return float(value)
