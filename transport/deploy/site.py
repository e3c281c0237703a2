"""Where a deployment runs and who is in it: the hub's address, the certificate directory, the
operator consoles (each its own node, user and file) and whether clients show certificates.

Every node is a Zenoh user of its own name and, with mutual TLS, the common name of its own
certificate from ``deploy/make_certs.sh``. Without named consoles one node ``console`` stands
for every operator station; with them each is ``console-<name>``, so one station is added or
revoked alone (its line in the router's ``users.txt``, its certificate).
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from transport.deploy.acl import ROLES
from transport.deploy.files import DeployError

_HUB = re.compile(r"(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9.-]+):[0-9]{1,5}")
_ENDPOINT = re.compile(r"tls/(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9.-]+):[0-9]{1,5}")
# A console's name ends up in a user name (users.txt splits at ':'), a file name, a
# certificate's CN and make_certs.sh's NODES list (split at spaces): keep it plain.
_CONSOLE = re.compile(r"[a-z0-9](?:[a-z0-9-]{0,14}[a-z0-9])?")
CONSOLE_NAMES = "1 to 16 of a-z, 0-9 and '-', starting and ending with a letter or digit"


@dataclass(frozen=True, slots=True)
class Site:
    """Where the deployment runs (the templates' defaults; change them per site).

    Attributes:
        hub: ``host:port`` the clients connect to (``tls/<hub>``); the host must be one of the
            router certificate's names.
        listen: the router's listen endpoint.
        cert_dir: the directory ``deploy/make_certs.sh`` filled, on every host.
        consoles: the operator consoles' names (``op1`` is node and user ``console-op1``,
            file ``console-op1.json5``); empty: one shared node ``console``.
        mtls: mutual TLS: the router requires a client certificate of the deployment's CA,
            every client shows its own, and the access control matches its common name
            together with its user name.
    """

    hub: str = "robot-hub.lan:7447"
    listen: str = "tls/0.0.0.0:7447"
    cert_dir: str = "/etc/omnisurf/zenoh"
    consoles: tuple[str, ...] = ()
    mtls: bool = False

    def __post_init__(self) -> None:
        if not _HUB.fullmatch(self.hub):
            raise DeployError(f"hub {self.hub!r}: allowed host:port, e.g. robot-hub.lan:7447")
        if not _ENDPOINT.fullmatch(self.listen):
            raise DeployError(f"listen {self.listen!r}: allowed tls/<address>:<port>")
        if not self.cert_dir.startswith("/") or any(c in self.cert_dir for c in '"\\\n'):
            raise DeployError(f"cert_dir {self.cert_dir!r}: allowed an absolute path")
        seen: set[str] = set()
        for name in self.consoles:
            if not _CONSOLE.fullmatch(name):
                raise DeployError(f"console {name!r}: allowed {CONSOLE_NAMES}, e.g. op1")
            if name in seen:
                raise DeployError(f"console {name!r} given twice: each console needs its own name")
            seen.add(name)

    @property
    def console_nodes(self) -> tuple[str, ...]:
        """The consoles' node (and user) names: ``console-<name>`` each, or ``console``."""
        return tuple(f"console-{n}" for n in self.consoles) or ("console",)

    @property
    def nodes(self) -> dict[str, tuple[str, ...]]:
        """Role -> its nodes, in ``ROLES`` order (the access control's policy -> subjects)."""
        return {role: self.console_nodes if role == "console" else (role,) for role in ROLES}

    @property
    def clients(self) -> tuple[str, ...]:
        """The nodes with a plain client file (the bridge's file also holds its plugin)."""
        return ("controller", "relay", *self.console_nodes)

    @property
    def files(self) -> tuple[str, ...]:
        """Every file ``render`` gives for this site."""
        return ("router.json5", "bridge.json5", *(f"{c}.json5" for c in self.clients))
