"""The relay over real Zenoh sessions on loopback: a stand-in controller (its own process group)
publishes arm and base commands at 500 Hz to the relay's keys, a stand-in bridge records the
profile's command keys. Forwarding clamps; a killed, hung or cut-off controller, a malformed, a
wrongly typed and a non-finite command put zeros on the arm and the base within 60 ms of the
last command (a safety requirement of the relay: the bound is asserted on the measured gap)."""

from __future__ import annotations

import signal
import time
from pathlib import Path

import pytest

from tests.transport.relay.rig import STOP_BOUND, Rig, running_rig, stop_gap, wait_for

ARM_CLAMPED = (0.1, -0.2, 3.14, -3.14, 0.3, 0.0)  # fake_controller's defaults, clipped at 3.14
BASE_CLAMPED = (1.0, 0.0, 1.5)  # (2, 0) m/s, 3 rad/s at 1.0 m/s, 1.5 rad/s
STOPPED = "stopped arm and base: "


def _forwarding(rig: Rig) -> float:
    wait_for(rig.bridge.forwarding, 30.0, f"forwarded commands\n{rig.why()}")
    return time.monotonic()


def _stop_gaps(rig: Rig, after: float, what: str) -> tuple[float, float]:
    """The gaps [s] between the last non-zero and the first zero on the arm and the base."""
    gaps = []
    for name, samples in (("arm", rig.bridge.arm), ("base", rig.bridge.base)):
        found = wait_for(
            lambda s=samples: stop_gap(s, after), 10.0, f"zeros on the {name} key\n{rig.why()}"
        )
        gaps.append(found[0])
    print(f"\n{what}: stop gap arm {gaps[0] * 1e3:.1f} ms, base {gaps[1] * 1e3:.1f} ms")
    assert max(gaps) <= STOP_BOUND, f"{what}: gaps {gaps} s over {STOP_BOUND} s\n{rig.why()}"
    return gaps[0], gaps[1]


def _fault(rig: Rig, *needles: str) -> str:
    def found() -> str | None:
        for text in rig.bridge.texts("fault"):
            if text.startswith(STOPPED) and all(n in text for n in needles):
                return text
        return None

    text = wait_for(found, 10.0, f"a fault event with {needles}\n{rig.why()}")
    wait_for(lambda: text in rig.relay.stderr(), 10.0, f"{text!r} on the relay's stderr")
    return text


def test_forwarding_clamps_and_a_killed_controller_stops_the_robot(tmp_path: Path) -> None:
    with running_rig(tmp_path) as rig:
        ctl = rig.controller()
        _forwarding(rig)
        arm, base = rig.bridge.arm[-1].values, rig.bridge.base[-1].values
        assert arm == pytest.approx(ARM_CLAMPED) and base == pytest.approx(BASE_CLAMPED)
        killed = time.monotonic()
        ctl.kill()
        _stop_gaps(rig, killed - 1.0, "SIGKILL")
        _fault(rig)
        # Zeros for one second at the command rate, then silence.
        wait_for(
            lambda: time.monotonic() - rig.bridge.arm[-1].t > 0.3, 10.0, "the relay going silent"
        )
        for name, samples, least in (("arm", rig.bridge.arm, 250), ("base", rig.bridge.base, 50)):
            first_zero = stop_gap(samples, killed - 1.0)
            assert first_zero is not None and first_zero[2].t >= killed, "stopped before the kill"
            zeros = [s for s in samples if s.t >= first_zero[2].t]
            assert all(s.zero for s in zeros), name
            span = zeros[-1].t - zeros[0].t
            assert 0.9 <= span <= 1.5, f"{name}: zeros for {span:.3f} s"
            assert len(zeros) >= least, f"{name}: {len(zeros)} zeros in {span:.3f} s"


def test_a_hung_controller_stops_the_robot_and_forwarding_resumes(tmp_path: Path) -> None:
    with running_rig(tmp_path) as rig:
        ctl = rig.controller()
        start = _forwarding(rig)
        ctl.signal(signal.SIGSTOP)
        _stop_gaps(rig, start, "SIGSTOP")
        _fault(rig, "no valid", "timeout 50 ms")
        resumed_after = time.monotonic()
        ctl.signal(signal.SIGCONT)
        wait_for(
            lambda: any(s.t > resumed_after and not s.zero for s in rig.bridge.arm[-50:]),
            10.0,
            f"forwarding after SIGCONT\n{rig.why()}",
        )
        assert any(text.startswith("forwarding") for text in rig.bridge.texts("info"))
        ctl.kill()


def test_a_controller_whose_link_is_cut_stops_the_robot(tmp_path: Path) -> None:
    with running_rig(tmp_path) as rig:
        rig.controller("--cut-after", "1.5")
        start = _forwarding(rig)
        _stop_gaps(rig, start, "link cut")
        _fault(rig)


@pytest.mark.parametrize(
    ("bad", "needles"),
    [
        ("malformed", ("arm command refused", "Float64MultiArray")),
        ("nan-arm", ("arm command refused", "NaN or infinite")),
        ("nan-base", ("base command refused", "NaN or infinite")),
        ("wrong-type", ("arm command refused", "wrong type", "std_msgs/msg/Float64")),
    ],
)
def test_a_bad_command_stops_the_robot_with_its_reason(
    tmp_path: Path, bad: str, needles: tuple[str, ...]
) -> None:
    with running_rig(tmp_path) as rig:
        ctl = rig.controller("--bad", bad, "--bad-on-signal")
        start = _forwarding(rig)
        ctl.signal(signal.SIGUSR1)  # the bad command, once forwarding (a stop, not a hold)
        text = _fault(rig, *needles)
        for samples in (rig.bridge.arm, rig.bridge.base):
            assert wait_for(lambda s=samples: stop_gap(s, start), 10.0, "zeros")
        # The controller keeps sending valid commands: forwarding resumes.
        stopped_at = next(t for t, _, x in rig.bridge.events if x == text)
        wait_for(
            lambda: any(
                t > stopped_at and x.startswith("forwarding") for t, _, x in rig.bridge.events
            ),
            10.0,
            f"forwarding again\n{rig.why()}",
        )
