"""The surfaces of a scenario as data: each kind's keys with their defaults, and the pose
convention. The simulator builds its world from them (``sim.surfaces``) and the console draws
them from a description's scenario TOML (``console.surfaces``), so both read
``[[world.surfaces]]`` the same way; docs/scenarios.md documents each key.

Every surface has ``pos`` (origin of its local frame in the world [m], required); the kinds with
an orientation have ``rpy``: roll, pitch, yaw [rad] about the fixed world axes,
``R = Rz(yaw) Ry(pitch) Rx(roll)`` mapping local to world.

Local frames: ``pipe`` along local x, origin at the centre of the axis; ``plane`` with its working
face normal along local +z, origin at the centre of the face, its thickness behind it along -z;
``sphere`` at its centre (no orientation); ``cylinder`` along local z, origin at the centre;
``wavy_panel`` ``h = amplitude sin(2 pi x / wavelength) cos(2 pi y / wavelength)`` along local +z
over the mean plane; ``mesh`` a triangle mesh file (STL, OBJ, PLY, GLB / glTF) in its own
coordinates, scaled.
"""

from __future__ import annotations

import tomllib
from collections.abc import Mapping, Sequence
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np
import tomli_w

from transport.wire.toml_bounds import toml_problem

ZERO_RPY = (0.0, 0.0, 0.0)

# Each kind's optional keys and their defaults (units: m, rad); the keys not listed here but
# required by a kind (a sphere's radius, a cylinder's radius and length, a mesh's path) have none.
DEFAULTS: Mapping[str, Mapping[str, Any]] = MappingProxyType(
    {
        "pipe": MappingProxyType(
            {"radius": 0.25, "length": 3.0, "rpy": ZERO_RPY, "supports": True}
        ),
        "plane": MappingProxyType({"size": (1.0, 1.0), "rpy": ZERO_RPY, "thickness": 0.02}),
        "sphere": MappingProxyType({}),
        "cylinder": MappingProxyType({"rpy": ZERO_RPY}),
        "wavy_panel": MappingProxyType(
            {
                "size": (1.0, 1.0),
                "amplitude": 0.02,
                "wavelength": 0.3,
                "rpy": ZERO_RPY,
                "resolution": 0.01,
            }
        ),
        "mesh": MappingProxyType(
            {
                "scale": 1.0,
                "rpy": ZERO_RPY,
                "concave": "exact",
                "resolution": 0.005,
                "tolerance": 0.005,
                "thickness": 0.02,
            }
        ),
    }
)
KINDS = tuple(DEFAULTS)


def rpy_matrix(rpy: Sequence[float] | np.ndarray) -> np.ndarray:
    """Rotation (3, 3), local to world, of fixed-axis roll-pitch-yaw [rad]:
    ``Rz(yaw) @ Ry(pitch) @ Rx(roll)``."""
    r, p, y = (float(a) for a in rpy)
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def shared_scenario_toml(source: str) -> str:
    """A scenario's source as it is shared with consoles: mesh paths cut to their file names
    (the controller's host's directories are none of a console's business; a console does not
    draw meshes). The recording keeps the full source, which alone reproduces the run. A text
    that does not read as TOML within the bounds of ``toml_bounds`` gives ""."""
    if toml_problem(source):
        return ""
    try:
        table = tomllib.loads(source)
    except tomllib.TOMLDecodeError:
        return ""
    for surface in table.get("world", {}).get("surfaces", []):
        if isinstance(surface, dict) and isinstance(surface.get("path"), str):
            surface["path"] = Path(surface["path"]).name
    header = [line for line in source.splitlines() if line.startswith("# ")][:8]
    return "\n".join(header) + "\n" + tomli_w.dumps(table)
