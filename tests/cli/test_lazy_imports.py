"""The CLI imports its commands' packages inside the commands (``omnisurf --help`` stays fast and
loads no MuJoCo); each function that does says why in a ``# lazy:`` comment."""

from __future__ import annotations

import ast
from pathlib import Path

CLI = Path(__file__).resolve().parents[2] / "omnisurf_cli"


def test_each_function_with_inner_imports_says_why() -> None:
    missing = []
    for path in sorted(CLI.glob("*.py")):
        text = path.read_text()
        lines = text.splitlines()
        for node in ast.walk(ast.parse(text)):
            if not isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                continue
            inner = [n for n in ast.walk(node) if isinstance(n, ast.Import | ast.ImportFrom)]
            body = "\n".join(lines[node.lineno - 1 : node.end_lineno])
            if inner and "# lazy:" not in body:
                missing.append(f"{path.name}:{node.lineno} {node.name}")
    assert missing == []
