"""The controller service over real Zenoh sessions on loopback, against the real MuJoCo world
(scenarios/pipe_brushing.toml, in wall-clock time), plus its lease and operator gate alone."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import zenoh

from analysis.run_log import unpack_raw_truth
from controller.params import ControllerParams, from_dict
from tests.transport.service.service_rig import (
    REPO,
    ROBOT,
    Rig,
    into_contact,
    wait_for,
)
from transport.service.lease import Lease
from transport.service.operator_gate import OperatorGate
from transport.wire import keys, operator_messages
from transport.wire.geometry import seconds
from transport.wire.params_toml import params_to_toml
from transport.wire.session import free_tcp_endpoint, open_session


def test_description_and_publication_rates(rig: Rig) -> None:
    """The state every 10th tick (50 Hz at 500 Hz), counted against the loop's own ticks, and the
    status every 0.1 s of the controller's clock (its stamps): a busy machine slows the loop
    below 500 Hz in wall-clock time, but not the state's share of its ticks."""
    c = rig.console
    d = c.description()
    assert d.robot == ROBOT and "<mujoco" in d.mjcf
    assert d.scenario_toml == rig.target.scenario_toml and "pipe" in d.scenario_toml
    assert from_dict(tomllib.loads(d.params_toml)) == rig.target.loop.tracker.params
    assert wait_for(lambda: len(c.status) > 0, 60.0)
    n_state, n_status = len(c.states), len(c.status)
    assert wait_for(lambda: len(c.status) - n_status > 20, 60.0)  # over 2 s of the status
    window, statuses = c.states[n_state:], c.status[n_status:]
    ticks = np.array([m.tick for _, m in window])
    stamps = np.array([seconds(m.header.stamp) for m in statuses])
    # each status's loop rate against its ticks and stamp and the previous status's
    rates = np.array([m.loop_rate_hz for m in statuses[1:]])
    derived = np.diff([m.ticks for m in statuses]) / np.diff(stamps)
    decimation = rig.service.state_decimation
    spacing = np.diff(ticks)  # ticks from one state to the next: the decimation, or a lost one
    period = float(np.median(np.diff(stamps)))
    wall = (window[-1][0] - window[0][0]) or 1.0  # arrival times [s]
    print(
        f"state every {np.median(spacing):.0f} ticks, {len(ticks)} of the "
        f"{(ticks[-1] - ticks[0]) // decimation + 1} a {decimation}-tick decimation gives "
        f"({len(ticks) / wall:.1f} Hz wall-clock); status every {period:.3f} s, "
        f"loop {np.median(rates):.0f} Hz"
    )
    assert decimation == 10  # the service's default: 50 Hz at 500 Hz
    assert np.all(ticks % decimation == 0) and np.median(spacing) == decimation, spacing
    assert len(ticks) >= 0.8 * ((ticks[-1] - ticks[0]) // decimation + 1)  # best effort: few lost
    assert 0.07 <= period <= 0.13
    s, st = c.state(), c.status[-1]
    assert s.mode == "idle" and s.header.frame_id == "odom" and len(s.joint_positions) == 9
    assert st.robot == ROBOT and st.target == "sim" and st.ticks > 500
    assert 0.8 <= float(np.median(rates / derived)) <= 1.25, (rates, derived)
    assert st.tick_p99_us >= st.tick_p50_us > 0.0
    assert st.controller_id == rig.service.controller_id and st.lease_holder == ""


def test_approach_teleop_base_following_and_deadman(rig: Rig) -> None:
    c, params = rig.console, rig.target.loop.tracker.params
    c.stream((0.0, 0.05, 0.0))  # along the pipe, streamed before and through the approach
    ticks = into_contact(c)
    c.stream((0.0, 0.05, 0.0))
    modes = [m.mode for _, m in c.states]
    assert "approach" in modes and modes.index("approach") < modes.index("teleop")
    # The pipe is about 2 cm beyond the tool at 2 cm/s: about 1 s of the loop's own time.
    print(f"contact {ticks * params.dt:.2f} s of loop time ({ticks} ticks) into the approach")
    assert ticks * params.dt < 1.7 and any("contact established" in e for e in c.events)
    assert wait_for(lambda: abs(c.state().base_command.linear.y - 0.05) < 0.003, 30.0)
    s = c.state()
    assert s.operator_base_command.linear.y == pytest.approx(0.05) and s.press_force > 5.0
    assert "stale_input" not in s.flags

    last_put = c.stop_stream()  # the deadman: no more input
    assert wait_for(lambda: abs(c.state().base_command.linear.y) < 1e-3, 30.0)
    # Stamps are the controller's clock, on which the rig in this process puts its commands too.
    stopped = [m for _, m in list(c.states) if seconds(m.header.stamp) > last_put]
    s = next(m for m in stopped if abs(m.base_command.linear.y) < 1e-3)
    print(f"base command zero {seconds(s.header.stamp) - last_put:.3f} s after the last command")
    assert seconds(s.header.stamp) - last_put < 0.6
    assert "stale_input" in s.flags and s.mode == "teleop"
    assert np.allclose(s.joint_velocity_command[:3], 0.0, atol=1e-3)


def test_stop_retracts_from_contact(rig: Rig) -> None:
    c = rig.console
    into_contact(c)
    start = time.monotonic()
    rig.service.stop()
    elapsed = time.monotonic() - start
    assert elapsed < 3.5
    assert unpack_raw_truth(rig.target.sim.truth())["pad_surface"] < 0  # off every surface
    assert wait_for(lambda: any("retracted; idle" in e for e in c.events), 1.0), c.events
    assert any(e.startswith("shutting down: retracting") for e in c.events)


def test_console_without_the_lease_is_refused_but_may_estop(rig: Rig) -> None:
    c1 = rig.console
    assert c1.lease("acquire").accepted
    c1.stream((0.0, 0.0, 0.0))
    c2 = rig.open_console("c2")
    reply = c2.lease("acquire")
    assert not reply.accepted and reply.holder == "c1" and "'c1'" in reply.reason
    for reply in (c2.mode("approach"), c2.params({"force_setpoint": 20.0})):
        assert not reply.accepted and "held by console 'c1'" in reply.reason
    for _ in range(5):
        c2.send((0.1, 0.0, 0.0))
    assert wait_for(lambda: rig.service.gate.refusals.get("lease", 0) >= 5, 2.0)
    assert wait_for(lambda: c1.status[-1].operator_refused >= 5, 1.0)
    assert c1.status[-1].lease_holder == "c1"
    c2.trajectory()
    c1.trajectory()
    assert wait_for(lambda: any("trajectory set by console 'c1'" in e for e in c1.events), 1.0)
    assert any(e.startswith("trajectory refused: console 'c2'") for e in c1.events)

    reply = c2.mode("estop")
    assert reply.accepted and reply.reason == ""
    assert wait_for(lambda: c1.state().mode == "stopped", 1.0)
    assert c1.state().fault == "estop"
    assert wait_for(lambda: any(e.startswith("E-STOP") for e in c2.events), 1.0)


def test_parameter_changes_are_all_or_nothing(rig: Rig) -> None:
    c = rig.console
    assert c.lease("acquire").accepted
    before = c.description().params_toml
    reply = c.params({"admittance.damping": 70.0, "force_setpoint": 80.0})
    assert not reply.accepted and "force_setpoint = 80.0" in reply.reason
    for bad, words in (({"no_such": 1.0}, "unknown parameter"), ({"dt": 0.001}, "dt")):
        reply = c.params(bad)
        assert not reply.accepted and words in reply.reason
    assert c.description().params_toml == before
    assert rig.target.loop.tracker.params == ControllerParams()  # the scenario sets 25 N

    reply = c.params({"admittance.damping": 70.0, "force_setpoint": 20.0})
    assert reply.accepted and reply.reason == ""
    table = tomllib.loads(c.description().params_toml)
    assert table["admittance"]["damping"] == 70.0 and table["force_setpoint"] == 20.0
    assert wait_for(lambda: c.state().force_setpoint == 20.0, 1.0)
    assert rig.target.loop.tracker.params.admittance.damping == 70.0


def test_safety_limits_cannot_change_while_the_controller_runs(rig: Rig) -> None:
    c = rig.console
    assert c.lease("acquire").accepted
    before = c.description().params_toml
    for change in (
        {"operator_timeout": 5.0},
        {"contact.force_limit": 200.0},
        {"tool_max_speed": 0.5},
        {"base.max_velocity": [1.5, 1.5, 3.0]},
        {"admittance.damping": 70.0, "operator_timeout": 0.3},  # all or nothing
    ):
        reply = c.params(change)
        assert not reply.accepted, change
        assert "set at start only" in reply.reason, reply.reason
        assert all(k in reply.reason for k in change if k != "admittance.damping"), reply.reason
    assert c.description().params_toml == before
    assert rig.target.loop.tracker.params == ControllerParams()


def test_random_bytes_on_the_operator_key_are_counted(rig: Rig) -> None:
    c = rig.console
    rng = np.random.default_rng(7)
    # Blocking congestion control: none of the 21 junk samples may be dropped on the way.
    raw = c.session.declare_publisher(
        keys.operator(ROBOT), congestion_control=zenoh.CongestionControl.BLOCK
    )
    for i in range(20):
        junk = rng.integers(0, 256, int(rng.integers(0, 600)), dtype=np.uint8).tobytes()
        raw.put(b"\x07" + junk if i % 2 else junk[:3])
    c.session.put(keys.operator(ROBOT), b"\x00\x01\x00\x00", encoding="text/plain")
    assert wait_for(lambda: rig.service.gate.refusals.get("decode", 0) == 21, 2.0)
    assert wait_for(lambda: c.status[-1].operator_refused == 21, 1.0)
    assert wait_for(lambda: any("refused (decode)" in e for e in c.events), 2.0)
    ticks, n_states = c.status[-1].ticks, len(c.states)
    # The service keeps running: more ticks in its (10 Hz) status and more states.
    assert wait_for(lambda: c.status[-1].ticks > ticks + 100 and len(c.states) > n_states + 10, 2.0)
    raw.undeclare()


def test_lease_expires_after_a_second_of_silence() -> None:
    changes: list[str] = []
    lease = Lease(1.0, clock=lambda: 0.0, on_change=changes.append)
    a = lease.request("acquire", "a", now=0.0).token
    assert len(a) == 32
    assert lease.use(a, "a", now=0.9) == ""  # heard from: renewed
    refused = lease.request("acquire", "b", now=1.5)
    assert not refused.accepted and "held by console 'a'" in refused.reason
    assert "nobody holds it" in lease.use(a, "a", now=2.0)  # 1.1 s of silence
    b = lease.request("acquire", "b", now=2.0).token
    assert b and b != a
    assert not lease.request("release", "a", a, now=2.1).accepted
    assert lease.request("release", "b", b, now=2.2).holder == ""
    assert [x.split(" by ")[0].split(" of ")[0] for x in changes] == [
        "lease acquired",
        "lease",
        "lease acquired",
        "lease released",
    ]


def _command(seq: int, stamp: float, console: str = "a") -> Any:
    return operator_messages.operator_command_to_msg(
        (0.0, 0.0), (0.1, 0.0, 0.0), stamp=stamp, seq=seq, console_id=console
    )


def test_gate_maps_stamps_by_the_fastest_delivery_and_refuses_replays() -> None:
    gate = OperatorGate()
    # Console clock 100 s behind; deliveries of 2 ms, 1 ms, then one held up for 150 ms.
    first, _ = gate.admit(_command(1, 0.0), arrival=100.002, lease_id="L1")
    second, _ = gate.admit(_command(2, 0.02), arrival=100.021, lease_id="L1")
    late, _ = gate.admit(_command(3, 0.04), arrival=100.19, lease_id="L1")
    assert first is not None and second is not None and late is not None
    assert first.stamp == pytest.approx(100.002) and second.stamp == pytest.approx(100.021)
    assert late.stamp == pytest.approx(100.041)  # 149 ms old on arrival: the deadman sees it
    replay, reason = gate.admit(_command(2, 0.06), arrival=100.2, lease_id="L1")
    assert replay is None and "not after 3" in reason and gate.refusals == {"sequence": 1}
    # Another lease (its own clock and numbering): the loop's seq and stamps keep increasing.
    other, _ = gate.admit(_command(1, 5.0, "b"), arrival=100.3, lease_id="L2")
    assert other is not None and other.seq > late.seq and other.stamp == pytest.approx(100.3)
    # The same console under a new lease starts over; a name alone shares nothing.
    again, _ = gate.admit(_command(1, 0.5), arrival=100.4, lease_id="L3")
    assert again is not None and again.seq > other.seq
    assert again.enabled
    # A released deadman reaches the loop as such (its stop and hold-to-run, not zero speeds).
    released = operator_messages.operator_command_to_msg(
        (0.0, 0.0), (0.1, 0.0, 0.0), stamp=0.6, seq=2, console_id="a", enable=False
    )
    let_go, _ = gate.admit(released, arrival=100.5, lease_id="L3")
    assert let_go is not None and not let_go.enabled and not let_go.base_velocity.any()


def test_parameters_toml_reads_back() -> None:
    params = ControllerParams(force_setpoint=20.0, weights=(1.0,) * 9)
    assert from_dict(tomllib.loads(params_to_toml(params))) == params


def test_the_cli_exits_0_on_sigint(tmp_path: Path) -> None:
    endpoint = free_tcp_endpoint()
    exe = Path(sys.executable).with_name("omnisurf")
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "omnisurf_cli.main"]
    console = open_session(connect=[endpoint])  # a peer: connects once the controller listens
    proc = None
    try:
        alive = threading.Event()
        console.liveliness().declare_subscriber(
            keys.alive("sim"),
            lambda s: alive.set() if s.kind == zenoh.SampleKind.PUT else None,
            history=True,
        )
        proc = subprocess.Popen(
            [*cmd, "controller", "--target", "sim", "--listen", endpoint, "--no-record"],
            cwd=REPO,
            env={**os.environ, "PYTHONUNBUFFERED": "1", "OMNISURF_RUNTIME_DIR": str(tmp_path)},
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        assert alive.wait(20.0), "no liveliness token from the controller"
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=5.0)
        assert proc.returncode == 0, err
        assert "stopped after" in err
    finally:
        if proc is not None and proc.poll() is None:
            proc.kill()
            proc.wait()
        console.close()
