"""Controller parameters as TOML text, for the ``RobotDescription`` reply.

The text reads back into the same parameters: ``controller.params.from_dict(tomllib.loads(text))``
gives an equal ``ControllerParams``. Top-level scalars come first, then one ``[section]`` per
nested parameter group (``[admittance]``, ``[contact]``, ...), each value with the units of
``controller/params.py`` (SI).
"""

from __future__ import annotations

import dataclasses
from typing import Any

from transport.wire.operator_messages import toml_value


def params_to_toml(params: Any) -> str:
    """TOML text of a (nested) parameter dataclass such as ``ControllerParams``.

    Args:
        params: the dataclass instance.

    Returns:
        The text, ending with a newline.

    Raises:
        CodecError: a field holds a value TOML cannot carry (not bool, int, float, str or a
            list of them).
    """
    lines: list[str] = []
    _section(params, "", lines)
    return "\n".join(lines).strip("\n") + "\n"


def _section(obj: Any, prefix: str, lines: list[str]) -> None:
    nested: list[tuple[str, Any]] = []
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        if dataclasses.is_dataclass(value):
            nested.append((f.name, value))
        else:
            lines.append(f"{f.name} = {toml_value(value)}")
    for name, value in nested:
        lines.extend(("", f"[{prefix}{name}]"))
        _section(value, f"{prefix}{name}.", lines)
