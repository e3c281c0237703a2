"""``omnisurf relay``: the timeout option's range, SIGTERM (zeros, then exit 0), a stamped base
profile (the base re-encoded in its type), and the relay loading only the wire."""

from __future__ import annotations

import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from tests.loaded_modules import loaded_by
from tests.transport.relay.rig import REPO, running_rig, wait_for
from transport.wire.robot_profile import DEFAULT_PROFILE, load_profile

LINT_IMPORTS = Path(sys.executable).with_name("lint-imports")


@pytest.mark.parametrize("value", ["0.005", "0.5", "0.2001", "nan"])
def test_a_timeout_outside_its_range_is_refused_naming_the_option(value: str) -> None:
    done = subprocess.run(
        [sys.executable, "-m", "omnisurf_cli.main", "relay", "--connect", "tcp/127.0.0.1:9"]
        + ["--timeout", value],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == 2, done.stderr
    assert "--timeout" in done.stderr and "[0.010, 0.200] s" in done.stderr, done.stderr


def test_sigterm_puts_zeros_and_exits_0(tmp_path: Path) -> None:
    robot = load_profile().name  # --robot given, as the controller's name
    with running_rig(tmp_path, "--timeout", "0.1", "--robot", robot) as rig:
        ctl = rig.controller()
        wait_for(rig.bridge.forwarding, 30.0, f"forwarding\n{rig.why()}")
        ctl.kill()  # first the controller, so nothing is forwarded after the relay's zeros
        wait_for(lambda: rig.bridge.arm[-1].zero, 10.0, "zeros after the controller's kill")
        ctl2 = rig.controller()
        wait_for(rig.bridge.forwarding, 30.0, f"forwarding again\n{rig.why()}")
        rig.relay.signal(signal.SIGTERM)
        assert rig.relay.proc.wait(20.0) == 0, rig.why()
        last_arm, last_base = rig.bridge.arm[-1], rig.bridge.base[-1]
        ctl2.kill()
        assert last_arm.zero and last_base.zero, rig.why()
        assert "SIGTERM; relay closing" in rig.relay.stderr()
        assert "timeout 100 ms" in rig.relay.stderr()


def test_a_stamped_base_profile_gets_twist_stamped_whatever_the_controller_sends(
    tmp_path: Path,
) -> None:
    profile = tmp_path / "stamped.toml"
    profile.write_text(DEFAULT_PROFILE.read_text().replace("stamped = false", "stamped = true"))
    with running_rig(tmp_path, profile_path=profile) as rig:
        assert rig.bridge.profile.base.stamped
        for args in ((), ("--stamped",)):  # Twist, then TwistStamped, named by their encoding
            ctl = rig.controller(*args)
            wait_for(rig.bridge.forwarding, 30.0, f"forwarding {args}\n{rig.why()}")
            assert rig.bridge.base[-1].values == pytest.approx((1.0, 0.0, 1.5))
            ctl.kill()
            wait_for(lambda: rig.bridge.base[-1].zero, 10.0, "zeros")


def test_importing_the_relay_loads_no_controller_sim_analysis_mujoco_or_pinocchio() -> None:
    bad = loaded_by(
        "transport.relay, omnisurf_cli.relay_commands",
        ("controller", "sim", "analysis", "console", "mujoco", "pinocchio"),
    )
    assert bad == [], f"the relay loaded: {' '.join(bad)}"


def test_a_planted_import_of_the_controller_breaks_the_relays_contract(tmp_path: Path) -> None:
    root = tmp_path / "repo"
    root.mkdir()
    for pkg in ("controller", "transport", "sim", "analysis", "console", "omnisurf_cli", "bench"):
        shutil.copytree(REPO / pkg, root / pkg, ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(REPO / "pyproject.toml", root / "pyproject.toml")
    path = root / "transport" / "relay" / "commands.py"
    path.write_text(path.read_text() + "\nimport controller.modes  # planted\n")
    done = subprocess.run(
        [str(LINT_IMPORTS), "--no-cache"],
        cwd=root,
        env={"PYTHONPATH": str(root), "PATH": "/usr/bin:/bin"},
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode != 0, done.stdout[-3000:]
    broken = done.stdout.split("Broken contracts", 1)[-1]
    assert "The safety relay imports only the wire" in broken, done.stdout[-3000:]
