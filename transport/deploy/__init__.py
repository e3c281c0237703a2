"""The deployment's Zenoh config files generated from a robot profile (``omnisurf
deploy-config``), so that the bridge's allow-lists, the router's access control and the
clients' files name the same keys as the controller and the relay. It imports only the wire.

API: ``render(profile, site)`` (file name -> JSON5 text: ``router.json5``, ``bridge.json5``,
``controller.json5``, ``relay.json5`` and ``console.json5``, or ``console-<name>.json5`` per
named console), its parts ``router_config``, ``bridge_config``, ``client_config`` and ``Site``
(hub address, listen endpoint, certificate directory, consoles, mutual TLS); ``write_files``
(atomic, refuses an existing different file unless forced) with its ``Written`` results and
``DeployError``; the access control's ``rules``, ``policies``, ``Rule``, ``ProfileKeys`` and
``ROLES``.
"""

from transport.deploy.acl import ROLES, ProfileKeys, Rule, policies, rules
from transport.deploy.files import DeployError, Written, write_files
from transport.deploy.render import (
    CLIENTS,
    FILES,
    bridge_config,
    client_config,
    render,
    router_config,
)
from transport.deploy.site import CONSOLE_NAMES, Site

__all__ = [
    "CLIENTS",
    "CONSOLE_NAMES",
    "FILES",
    "ROLES",
    "DeployError",
    "ProfileKeys",
    "Rule",
    "Site",
    "Written",
    "bridge_config",
    "client_config",
    "policies",
    "render",
    "router_config",
    "rules",
    "write_files",
]
