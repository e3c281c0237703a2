"""Hypothesis strategies for any message of the type store, built from its field definitions."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
from hypothesis import strategies as st
from rosbags.typesys.base import Nodetype, normalize_fieldname

from transport.wire.msgtypes import msg_class, typestore

_INT_RANGES = {
    "int8": (-(2**7), 2**7 - 1),
    "uint8": (0, 2**8 - 1),
    "byte": (0, 2**8 - 1),
    "char": (0, 2**8 - 1),
    "int16": (-(2**15), 2**15 - 1),
    "uint16": (0, 2**16 - 1),
    "int32": (-(2**31), 2**31 - 1),
    "uint32": (0, 2**32 - 1),
    "int64": (-(2**63), 2**63 - 1),
    "uint64": (0, 2**64 - 1),
}
_DTYPES = {
    "float64": np.float64,
    "float32": np.float32,
    **{
        k: getattr(np, k)
        for k in ("int8", "uint8", "int16", "uint16", "int32", "uint32", "int64", "uint64")
    },
}
_TEXT = st.text(
    st.characters(blacklist_categories=("Cs",), blacklist_characters="\x00"), max_size=16
)
MAX_ITEMS = 4


def _base(typ: str, finite: bool) -> st.SearchStrategy[Any]:
    if typ == "bool":
        return st.booleans()
    if typ == "string":
        return _TEXT
    if typ in ("float64", "float32"):
        width = 64 if typ == "float64" else 32
        return st.floats(allow_nan=not finite, allow_infinity=not finite, width=width)
    lo, hi = _INT_RANGES[typ]
    return st.integers(lo, hi)


def _node(desc: Any, finite: bool) -> st.SearchStrategy[Any]:
    kind, arg = desc
    if kind == Nodetype.BASE:
        return _base(arg[0], finite)
    if kind == Nodetype.NAME:
        return message(arg, finite)
    (sub_kind, sub_arg), length = arg
    numeric = sub_kind == Nodetype.BASE and sub_arg[0] in _DTYPES
    size = (
        {"min_size": length, "max_size": length}
        if kind == Nodetype.ARRAY
        else {"max_size": MAX_ITEMS}
    )
    items = st.lists(_node((sub_kind, sub_arg), finite), **size)
    if numeric:
        dtype = _DTYPES[sub_arg[0]]
        return items.map(lambda v: np.array(v, dtype=dtype))
    return items


def message(type_name: str, finite: bool = False) -> st.SearchStrategy[Any]:
    """Any message of ``type_name`` (NaN and infinities unless ``finite``)."""
    cls = msg_class(type_name)
    _consts, fields = typestore().fielddefs[type_name]
    names = [normalize_fieldname(name) for name, _desc in fields]
    return st.builds(
        lambda *values: cls(**dict(zip(names, values, strict=True))),
        *[_node(desc, finite) for _name, desc in fields],
    )


def same(a: Any, b: Any) -> bool:
    """Deep equality of two messages, NaN equal to NaN, arrays compared by dtype and value."""
    if dataclasses.is_dataclass(a):
        _consts, fields = typestore().fielddefs[a.__msgtype__]
        names = [normalize_fieldname(name) for name, _desc in fields]
        return type(a) is type(b) and all(same(getattr(a, n), getattr(b, n)) for n in names)
    if isinstance(a, np.ndarray):
        return (
            isinstance(b, np.ndarray)
            and a.dtype == b.dtype
            and np.array_equal(a, b, equal_nan=a.dtype.kind == "f")
        )
    if isinstance(a, list):
        return isinstance(b, list) and len(a) == len(b) and all(map(same, a, b))
    if isinstance(a, float):
        return (math.isnan(a) and math.isnan(b)) or a == b
    return a == b
