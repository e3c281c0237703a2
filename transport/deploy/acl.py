"""The hub router's access control, derived from a robot profile: who may put, subscribe to,
query, serve and announce what.

Zenoh 1.10 access control under ``default_permission: "deny"``: every message a node sends to
the router is checked on ``ingress`` against the node's subject, every message the router
forwards to a node on ``egress``; a rule allows its messages on keys that *include* the
message's key (``a/**`` includes ``a/b``; a wildcard never matches a chunk that starts with
``@``, so ``@/*/@ros2_lv/**`` and ``<key>/@adv/**`` are named as they are). A publisher must
also see the subscribers (``declare_subscriber`` on egress), or it goes silent after one sample.

Roles, one policy each (``ROLES``); a role's nodes are its subjects (``Site.nodes``), each
matched by its user name and, with mutual TLS, its certificate's common name:

- ``bridge``: zenoh-bridge-ros2dds. Publishes the profile's robot topics (the latched ones with
  their ``@adv`` cache and publisher-detection tokens), receives the command topics, serves the
  F/T zeroing service, declares its route tokens ``@/<zid>/@ros2_lv/...``.
- ``relay``: the safety relay, the ONLY role that may put on the arm's and the base's
  command keys. It receives ``omnisurf/<robot>/relay/{arm,base}``, announces
  ``relay/alive``, publishes ``relay/events`` and watches the controller's ``alive`` token.
- ``controller``: puts on the relay's command keys and its own keys (state, status, events),
  serves ``cmd/**`` and ``description``; reads the robot's topics, the latched ones' history
  (``<key>/@adv/**``), the bridge's route tokens, the relay's token and events and the
  consoles' tokens; calls the F/T zeroing service. ``omnisurf replay`` runs as this role under
  the replay's own root ``omnisurf_replay/<robot>/`` (state, events, ``ros/**``, its status,
  description and control) and looks for the live controller's token before it starts.
- ``console``: every operator console (``console``, or ``console-<name>`` each): puts and
  queries on ``omnisurf/*/cmd/**`` only (and a replay's ``replay/control``), reads
  ``omnisurf/**`` and ``omnisurf_replay/**``.
"""

from __future__ import annotations

from dataclasses import dataclass

from transport.wire import bridge_routes, keys
from transport.wire.robot_profile import RobotProfile

ROLES = ("controller", "console", "bridge", "relay")
PUT = ("put", "delete")


@dataclass(frozen=True, slots=True)
class Rule:
    """One access-control rule.

    Attributes:
        id: its id (``<role>_<what>``).
        flows: ``ingress`` and/or ``egress``.
        messages: the Zenoh message kinds it allows.
        key_exprs: the keys it allows them on.
        comment: one line saying what it is for ("" for none).
    """

    id: str
    flows: tuple[str, ...]
    messages: tuple[str, ...]
    key_exprs: tuple[str, ...]
    comment: str = ""

    @property
    def role(self) -> str:
        """The role whose policy lists this rule."""
        return self.id.split("_", 1)[0]


@dataclass(frozen=True, slots=True)
class ProfileKeys:
    """Every key the access control names, from a profile.

    Attributes:
        robot: the ``<robot>`` of omnisurf's keys (the profile's name).
        arm, base: the bridge keys of the arm's and the base's command topics.
        feedback: the keys of the robot's streaming topics (joint states, wrench, odometry,
            speed scaling).
        latched: the keys of its latched topics (robot mode, safety mode, program running).
        service: the key of the F/T zeroing service.
    """

    robot: str
    arm: str
    base: str
    feedback: tuple[str, ...]
    latched: tuple[str, ...]
    service: str

    @staticmethod
    def of(profile: RobotProfile) -> ProfileKeys:
        """The keys of ``profile``."""
        a, b = profile.arm, profile.base
        k = profile.key
        return ProfileKeys(
            robot=keys.check_name("robot name", profile.name),
            arm=k(a.command_topic),
            base=k(b.command_topic),
            feedback=(
                k(a.joint_states_topic),
                k(a.wrench_topic),
                k(b.odometry_topic),
                k(a.speed_scaling_topic),
            ),
            latched=(k(a.robot_mode_topic), k(a.safety_mode_topic), k(a.program_running_topic)),
            service=k(a.zero_ftsensor_service),
        )

    @property
    def commands(self) -> tuple[str, ...]:
        """The robot's command keys (arm, base)."""
        return (self.arm, self.base)

    @property
    def published(self) -> tuple[str, ...]:
        """Every key the bridge publishes on (streams, then latched topics)."""
        return self.feedback + self.latched

    @property
    def latched_history(self) -> tuple[str, ...]:
        """The latched topics' AdvancedPublisher spaces: ``<key>/@adv/**``."""
        return tuple(f"{key}/@adv/**" for key in self.latched)


def rules(profile: RobotProfile) -> list[Rule]:
    """Every rule, in the order the router's file lists them."""
    pk = ProfileKeys.of(profile)
    r = keys.robot_prefix(pk.robot)
    relay_in = (keys.relay_arm(pk.robot), keys.relay_base(pk.robot))
    routes = bridge_routes.ALL_ROUTES
    # ``omnisurf replay`` runs on the controller PC as the controller's user, under the replay's
    # own root (keys.REPLAY_ROOT): its state, events, status and robot feedback there only.
    rr = keys.REPLAY_ROOT
    own_puts = (
        keys.state(pk.robot),
        keys.status(pk.robot),
        keys.events(pk.robot),
        keys.state(pk.robot, rr),
        keys.events(pk.robot, rr),
        keys.replay_status(pk.robot),
        f"{keys.robot_prefix(pk.robot, rr)}/ros/**",
    )
    served = (
        keys.commands(pk.robot),
        keys.description(pk.robot),
        keys.description(pk.robot, rr),
        keys.replay_control(pk.robot),
    )
    watched = (
        keys.relay_events(pk.robot),
        keys.relay_alive(pk.robot),
        keys.consoles_alive(pk.robot),
        keys.alive(pk.robot),  # a replay refuses to start beside its live controller
    )
    # Knowing that a node subscribes is harmless and a console subscribes to omnisurf/** (or a
    # replay's omnisurf_replay/**): each publisher sees every subscriber.
    interest = (f"{keys.ROOT}/**", f"{rr}/**")
    # fmt: off
    return [
        # --- the robot's command topics: the relay puts, the bridge receives ---
        Rule("relay_cmd_send", ("ingress",), PUT, pk.commands,
             "Only the relay puts on the robot's command topics (arm joint speeds, base twist)"),
        Rule("relay_cmd_send_interest", ("egress",), ("declare_subscriber",), pk.commands,
             "(a publisher must see the subscribers, or it goes silent after one sample)"),
        Rule("bridge_cmd_receive_in", ("ingress",), ("declare_subscriber",), pk.commands,
             "... and the bridge receives them."),
        Rule("bridge_cmd_receive_out", ("egress",), PUT, pk.commands),
        # --- the relay's keys: the controller puts, the relay receives ---
        Rule("controller_relay_send", ("ingress",), PUT, relay_in,
             "The controller's commands go to the relay ..."),
        Rule("controller_relay_send_interest", ("egress",), ("declare_subscriber",), relay_in),
        Rule("relay_relay_receive_in", ("ingress",), ("declare_subscriber",), relay_in,
             "... which receives them,"),
        Rule("relay_relay_receive_out", ("egress",), PUT, relay_in),
        Rule("relay_alive", ("ingress",), ("liveliness_token",), (keys.relay_alive(pk.robot),),
             "announces itself,"),
        Rule("relay_events_send", ("ingress",), PUT, (keys.relay_events(pk.robot),),
             "reports its stops,"),
        Rule("relay_events_interest", ("egress",), ("declare_subscriber",), interest),
        Rule("relay_watch_in", ("ingress",),
             ("declare_liveliness_subscriber", "liveliness_query"), (keys.alive(pk.robot),),
             "and watches the controller's token."),
        Rule("relay_watch_out", ("egress",), ("liveliness_token", "reply"),
             (keys.alive(pk.robot),)),
        # --- the robot's state topics: the bridge puts, the controller subscribes ---
        Rule("bridge_state_send", ("ingress",), PUT, pk.published,
             "Robot state topics: the bridge puts, the controller subscribes."),
        Rule("bridge_state_send_interest", ("egress",), ("declare_subscriber",), pk.published),
        Rule("controller_state_receive_in", ("ingress",), ("declare_subscriber",), pk.published),
        Rule("controller_state_receive_out", ("egress",), PUT, pk.published),
        # --- latched topics: the bridge's AdvancedPublisher cache, the controller's history ---
        Rule("bridge_latched_serve_in", ("ingress",),
             ("declare_queryable", "liveliness_token"), pk.latched_history,
             "Latched topics: the bridge's AdvancedPublisher cache and publisher tokens ..."),
        Rule("bridge_latched_serve_out", ("egress",), ("query",), pk.latched_history),
        Rule("bridge_latched_reply", ("ingress",), ("reply",), pk.latched,
             "(a reply from the cache carries the sample's own key)"),
        Rule("controller_latched_history_in", ("ingress",),
             ("query", "declare_liveliness_subscriber", "liveliness_query"), pk.latched_history,
             "... queried by the controller's advanced subscribers (history, late publishers)."),
        Rule("controller_latched_history_out", ("egress",),
             ("declare_queryable", "liveliness_token"), pk.latched_history),
        Rule("controller_latched_reply", ("egress",), ("reply",), pk.latched),
        # --- the F/T zeroing service: the bridge serves, the controller calls ---
        Rule("bridge_service_serve_in", ("ingress",), ("declare_queryable", "reply"),
             (pk.service,), "The F/T zeroing service: the bridge serves it, the controller calls."),
        Rule("bridge_service_serve_out", ("egress",), ("query",), (pk.service,)),
        Rule("controller_service_call_in", ("ingress",), ("query",), (pk.service,)),
        Rule("controller_service_call_out", ("egress",), ("declare_queryable", "reply"),
             (pk.service,)),
        # --- the bridge's admin space and route tokens; the controller reads the routes ---
        Rule("bridge_admin_in", ("ingress",),
             ("liveliness_token", "declare_queryable", "reply"), ("@/**", routes),
             "The bridge's admin space and route tokens (@/<zid>/@ros2_lv/<kind>/<key>/<type>)"),
        Rule("bridge_admin_out", ("egress",),
             ("query", "declare_liveliness_subscriber", "liveliness_query"), ("@/**", routes)),
        Rule("controller_routes_in", ("ingress",),
             ("declare_liveliness_subscriber", "liveliness_query"), (routes,),
             "... whose route types the controller checks against the profile."),
        Rule("controller_routes_out", ("egress",), ("liveliness_token", "reply"), (routes,)),
        # --- the controller's own keys ---
        Rule("controller_publish", ("ingress",), PUT, own_puts,
             f"The controller publishes its state, status, events (a replay's status) of {r} ..."),
        Rule("controller_publish_interest", ("egress",), ("declare_subscriber",), interest),
        Rule("controller_serve_in", ("ingress",),
             ("declare_subscriber", "declare_queryable", "reply"), served,
             "... takes the consoles' commands, serves its description (a replay's control) ..."),
        Rule("controller_serve_out", ("egress",), (*PUT, "query"), served),
        Rule("controller_alive", ("ingress",), ("liveliness_token",), (keys.alive(pk.robot),),
             "... announces itself ..."),
        Rule("controller_watch_in", ("ingress",),
             ("declare_subscriber", "declare_liveliness_subscriber", "liveliness_query"), watched,
             "... and watches the relay and the consoles."),
        Rule("controller_watch_out", ("egress",), (*PUT, "liveliness_token", "reply"), watched),
        # --- consoles, as before: commands on omnisurf/*/cmd/** only, read everything ---
        Rule("console_cmd_in", ("ingress",), (*PUT, "query"),
             (f"{keys.ROOT}/*/cmd/**", f"{keys.REPLAY_ROOT}/*/replay/control"),
             "A console sends commands (puts and queries) on omnisurf/*/cmd/** only (and a "
             "replay's control) ..."),
        Rule("console_cmd_out", ("egress",), ("declare_subscriber", "declare_queryable", "reply"),
             (f"{keys.ROOT}/*/cmd/**", f"{keys.REPLAY_ROOT}/*/replay/control")),
        Rule("console_alive", ("ingress",), ("liveliness_token",),
             (f"{keys.ROOT}/*/console/*/alive",), "... announces itself ..."),
        Rule("console_read_in", ("ingress",),
             ("declare_subscriber", "query", "declare_liveliness_subscriber", "liveliness_query"),
             (f"{keys.ROOT}/**", f"{keys.REPLAY_ROOT}/**"),
             "... subscribes to (and queries) everything of omnisurf and its replays ..."),
        Rule("console_read_out", ("egress",),
             (*PUT, "reply", "declare_queryable", "liveliness_token"),
             (f"{keys.ROOT}/**", f"{keys.REPLAY_ROOT}/**"), "... and receives it."),
    ]
    # fmt: on


def policies(all_rules: list[Rule]) -> dict[str, list[str]]:
    """Role -> the ids of its rules, in ``ROLES`` order."""
    out: dict[str, list[str]] = {role: [] for role in ROLES}
    for rule in all_rules:
        out[rule.role].append(rule.id)
    return out
