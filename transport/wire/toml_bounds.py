"""Bounds on TOML text read from a file or a message, checked before parsing: ``tomllib``
recurses once per level of nesting, so a few thousand ``[`` end in a ``RecursionError`` (not a
``TOMLDecodeError``) that would escape whoever asked; and a huge text costs memory to parse.

``toml_problem`` scans the text once, outside strings and comments, for the deepest nesting of
arrays and inline tables; the project's own files nest a few levels.
"""

from __future__ import annotations

MAX_DEPTH = 32  # arrays and inline tables nested in one value
MAX_BYTES = 1 << 20  # 1 MiB: a scenario, a profile, a parameter file


def nesting_depth(text: str) -> int:
    """The deepest nesting of ``[``/``{`` in values (table headers count one), outside strings
    and comments."""
    depth = deepest = 0
    i, n = 0, len(text)
    while i < n:
        c = text[i]
        if c == "#":
            j = text.find("\n", i)
            i = n if j < 0 else j
            continue
        if c in "\"'":
            quote = text[i : i + 3] if text[i : i + 3] in ('"""', "'''") else c
            j = i + len(quote)
            while j < n:
                if c == '"' and text[j] == "\\":
                    j += 2
                    continue
                if text.startswith(quote, j):
                    break
                if len(quote) == 1 and text[j] == "\n":
                    break
                j += 1
            i = j + len(quote)
            continue
        if c in "[{":
            depth += 1
            deepest = max(deepest, depth)
        elif c in "]}":
            depth = max(0, depth - 1)
        i += 1
    return deepest


def toml_problem(text: str, max_bytes: int = MAX_BYTES, max_depth: int = MAX_DEPTH) -> str:
    """Why ``text`` is refused before parsing ("" when it is within the bounds)."""
    size = len(text.encode("utf-8", errors="replace"))
    if size > max_bytes:
        return f"{size} bytes of TOML: allowed at most {max_bytes}"
    depth = nesting_depth(text)
    if depth > max_depth:
        return f"TOML nested {depth} deep: allowed at most {max_depth} levels"
    return ""
