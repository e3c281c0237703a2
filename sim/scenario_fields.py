"""Field checks shared by the scenario loader: each refusal names the key, the value and what
is allowed."""

from __future__ import annotations

import math
import tomllib
from typing import Any

from sim.errors import SimError


class ScenarioError(SimError, ValueError):
    """A scenario file or override is not valid; the message names the key."""


def flatten(t: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in t.items():
        if isinstance(v, dict):
            out.update(flatten(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def subtable(t: dict[str, Any], name: str) -> dict[str, Any]:
    value = t.get(name, {})
    if not isinstance(value, dict):
        raise ScenarioError(f"{name}: expected a table, got {value!r}")
    return value


def only(t: dict[str, Any], prefix: str, allowed: set[str]) -> None:
    for k in t:
        if k not in allowed:
            raise ScenarioError(f"{prefix}{k}: unknown key; allowed {sorted(allowed)}")


def number(
    t: dict[str, Any], key: str, name: str, default: float, lo: float, hi: float, unit: str
) -> float:
    v = t.get(name, default)
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise ScenarioError(f"{key} = {v!r}: expected a number [{unit}]")
    if not lo <= v <= hi:
        raise ScenarioError(f"{key} = {v} {unit} is not allowed: must be in [{lo}, {hi}]")
    return float(v)


def vector(
    t: dict[str, Any], key: str, name: str, default: tuple[float, ...], n: int, bound: float
) -> tuple[float, ...]:
    v = t.get(name, default)
    if (
        not isinstance(v, list | tuple)
        or len(v) != n
        or not all(isinstance(x, int | float) and not isinstance(x, bool) for x in v)
    ):
        raise ScenarioError(f"{key} = {v!r}: expected a list of {n} numbers")
    if not all(math.isfinite(x) and abs(x) <= bound for x in v):
        raise ScenarioError(f"{key} = {v!r} is not allowed: each within ±{bound}")
    return tuple(float(x) for x in v)


def apply_override(table: dict[str, Any], item: str) -> None:
    key, sep, raw = item.partition("=")
    if not sep or not key.strip():
        raise ScenarioError(f"--set {item!r}: expected key=value")
    try:
        value = tomllib.loads(f"v = {raw.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw.strip()
    parts = key.strip().split(".")
    node = table
    for part in parts[:-1]:
        nxt = node.setdefault(part, {})
        if not isinstance(nxt, dict):
            raise ScenarioError(f"--set {key}: {part} is not a table")
        node = nxt
    node[parts[-1]] = value
