"""A stand-in controller for the relay's tests and benchmark (run as ``python -m``): declares
the controller's liveliness token and publishes arm and base commands to the relay's keys at a
fixed rate until killed; optionally one bad command, or a session closed without a stop."""

from __future__ import annotations

import argparse
import math
import signal
import time

from transport.wire import codec, keys, qos, ros_messages
from transport.wire import msgtypes as t
from transport.wire.geometry import planar_twist
from transport.wire.session import open_session

BAD = ("none", "malformed", "nan-arm", "nan-base", "wrong-type")


def _floats(text: str) -> list[float]:
    return [float(v) for v in text.split(",")]


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--connect", required=True)
    p.add_argument("--robot", required=True)
    p.add_argument("--rate", type=float, default=500.0)
    p.add_argument("--arm", type=_floats, default=[0.1, -0.2, 5.0, -5.0, 0.3, 0.0])
    p.add_argument("--base", type=_floats, default=[2.0, 0.0, 3.0])
    p.add_argument("--stamped", action="store_true", help="the base as TwistStamped")
    p.add_argument("--bad", choices=BAD, default="none")
    p.add_argument("--bad-after", type=float, default=1.0, help="[s] after the first command")
    p.add_argument("--bad-on-signal", action="store_true", help="the bad command on SIGUSR1")
    p.add_argument("--cut-after", type=float, default=0.0, help="close the session after [s]")
    a = p.parse_args()
    session = open_session(connect=[a.connect])
    token = session.liveliness().declare_token(keys.alive(a.robot))
    opts = qos.ROBOT_COMMAND.publisher_options()
    base_type = t.TWIST_STAMPED if a.stamped else t.TWIST
    arm_pub = session.declare_publisher(
        keys.relay_arm(a.robot), encoding=codec.encoding_of(t.FLOAT64_MULTI_ARRAY), **opts
    )
    base_pub = session.declare_publisher(
        keys.relay_base(a.robot), encoding=codec.encoding_of(base_type), **opts
    )
    arm = codec.encode(ros_messages.float64_multi_array_msg(a.arm))
    period = 1.0 / a.rate
    start = time.monotonic()
    next_t = start
    bad_sent = a.bad == "none"
    bad_asked: list[bool] = []
    signal.signal(signal.SIGUSR1, lambda _s, _f: bad_asked.append(True))
    while True:
        now = time.monotonic()
        if a.cut_after and now - start >= a.cut_after:
            session.close()  # abruptly: no zero command, the token goes with the session
            del token
            while True:
                time.sleep(1.0)
        due = bool(bad_asked) if a.bad_on_signal else now - start >= a.bad_after
        if not bad_sent and due:
            bad_sent = True
            if a.bad == "malformed":
                arm_pub.put(b"\x00\x01\x00\x00\xff\xff\xff\x7fnot a Float64MultiArray")
            elif a.bad == "nan-arm":
                arm_pub.put(codec.encode(ros_messages.float64_multi_array_msg([math.nan] * 6)))
            elif a.bad == "nan-base":
                base_pub.put(codec.encode(planar_twist((math.inf, 0.0, 0.0))))
            elif a.bad == "wrong-type":
                session.put(
                    keys.relay_arm(a.robot),
                    codec.encode(ros_messages.speed_scaling_msg(1.0)),
                    encoding=codec.encoding_of(t.FLOAT64),
                )
        arm_pub.put(arm)
        if a.stamped:
            base_pub.put(codec.encode(ros_messages.twist_stamped_msg(a.base, stamp=time.time())))
        else:
            base_pub.put(codec.encode(planar_twist(a.base)))
        next_t += period
        delay = next_t - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        else:
            next_t = time.monotonic()


if __name__ == "__main__":
    main()
