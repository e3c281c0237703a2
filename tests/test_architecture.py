"""The layout's rules hold (docs/architecture.md): the import-linter contracts in pyproject.toml
pass, and fail when a back-edge or a cycle is planted; the console's process loads nothing of
the controller, the simulator, MuJoCo or pinocchio; library code imports the project at module
level only; files stay short."""

from __future__ import annotations

import ast
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from tests.loaded_modules import loaded_by

REPO = Path(__file__).resolve().parents[1]
PACKAGES = (
    "controller",
    "transport",
    "sim",
    "analysis",
    "console",
    "tuning",
    "omnisurf_cli",
    "bench",
)
LINT_IMPORTS = Path(sys.executable).with_name("lint-imports")
MAX_LINES = 400


def _lint_imports(root: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [str(LINT_IMPORTS), "--no-cache"],
        cwd=root,
        env={"PYTHONPATH": str(root), "PATH": "/usr/bin:/bin"},
        capture_output=True,
        text=True,
        timeout=600,
    )


def _copy_tree(tmp: Path) -> Path:
    root = tmp / "repo"
    root.mkdir()
    for pkg in PACKAGES:
        shutil.copytree(REPO / pkg, root / pkg, ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(REPO / "pyproject.toml", root / "pyproject.toml")
    return root


def test_the_import_contracts_are_kept() -> None:
    done = _lint_imports(REPO)
    assert done.returncode == 0, done.stdout[-4000:] + done.stderr[-2000:]
    assert "0 broken" in done.stdout


@pytest.mark.parametrize(
    ("module", "planted", "contract"),
    [
        ("controller/scalar.py", "import sim.world", "The control law imports numpy and pinocchio"),
        ("transport/wire/qos.py", "import controller.modes", "The wire imports nothing else"),
        ("transport/service/lease.py", "import sim.scenario", "Packages, top to bottom"),
        ("console/flags.py", "import transport.service.lease", "The console speaks only"),
        ("analysis/run_log.py", "import analysis.metrics", "No import cycles"),
    ],
)
def test_a_planted_back_edge_breaks_its_contract(
    tmp_path: Path, module: str, planted: str, contract: str
) -> None:
    root = _copy_tree(tmp_path)
    path = root / module
    path.write_text(path.read_text() + f"\n{planted}  # planted\n")
    done = _lint_imports(root)
    assert done.returncode != 0, done.stdout[-3000:]
    broken = done.stdout.split("Broken contracts", 1)[-1]
    assert contract in broken, done.stdout[-3000:]


def test_the_console_process_loads_no_controller_sim_mujoco_or_pinocchio() -> None:
    bad = loaded_by("console.app", ("controller", "sim", "analysis", "mujoco", "pinocchio"))
    assert bad == [], f"the console loaded: {' '.join(bad)}"


def _library_files() -> list[Path]:
    return sorted(p for pkg in PACKAGES for p in (REPO / pkg).rglob("*.py"))


def _inner_project_imports(path: Path) -> list[str]:
    tree = ast.parse(path.read_text())
    top = {id(node) for node in tree.body}
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module and not node.level:
            names = [node.module]
        elif isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        else:
            continue
        if id(node) not in top and any(n.split(".")[0] in PACKAGES for n in names):
            found.append(f"{path.relative_to(REPO)}:{node.lineno} {', '.join(names)}")
    return found


def test_library_code_imports_the_project_at_module_level_only() -> None:
    # The CLI imports its commands' packages lazily, so `omnisurf --help` loads no MuJoCo.
    inner = [
        hit
        for path in _library_files()
        if path.parts[len(REPO.parts)] != "omnisurf_cli"
        for hit in _inner_project_imports(path)
    ]
    assert inner == []


def test_no_file_is_over_400_lines_without_a_reason_at_its_top() -> None:
    long = []
    for path in _library_files():
        text = path.read_text()
        if text.count("\n") > MAX_LINES and "Long file:" not in (
            ast.get_docstring(ast.parse(text)) or ""
        ):
            long.append(f"{path.relative_to(REPO)} ({text.count(chr(10))} lines)")
    assert long == []


def test_every_transport_error_derives_from_transport_error() -> None:
    import importlib
    import inspect

    from transport import TransportError

    errors = []
    for path in sorted((REPO / "transport").rglob("*.py")):
        name = ".".join(path.relative_to(REPO).with_suffix("").parts).removesuffix(".__init__")
        module = importlib.import_module(name)
        for _, cls in inspect.getmembers(module, inspect.isclass):
            if issubclass(cls, Exception) and cls.__module__ == name:
                errors.append(cls)
    assert len(errors) >= 8
    assert [e.__qualname__ for e in errors if not issubclass(e, TransportError)] == []


def test_every_package_is_in_the_wheel() -> None:
    import tomllib

    listed = set(
        tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"]
    )
    found = {
        ".".join(init.parent.relative_to(REPO).parts)
        for pkg in PACKAGES
        for init in (REPO / pkg).rglob("__init__.py")
    }
    assert found - listed == set()
