"""One commanding tab: which browser client (tab) of a console may command.

viser's GUI handles are shared by every client of a server: without this, tab B's sliders steer
while tab A holds Enable, and both press the mode buttons. The seat names one client, the
commander: the first tab to use a command control (Take control, Enable, a mode button) while
none commands. The others watch: the controls ask :meth:`CommandSeat.claim` and ignore what a
watching tab presses, and the inputs given to :meth:`CommandSeat.guard` (the joystick sliders,
the trajectory and tuning inputs and their buttons) drop a watching tab's changes before viser
applies them, and put that tab's widget back to the shared value. The E-STOP is never asked.

Each tab gets a line of its own (``this tab commands`` / ``another tab commands``) and, while
another tab commands, a **Take over** button: it hands the seat to that tab through
``on_take_over`` (``console.controls`` stops a held Enable first). A commander that closes its
tab frees the seat.

How it hooks into viser 1.1: per-tab widgets are ``client.gui`` elements nested in the server's
panel; the guard wraps the server's ``GuiUpdateMessage`` handlers (viser's ``GuiApi``
``_handle_gui_updates``, which sets the shared value and broadcasts it to the other tabs before
any callback runs, so a callback could only undo a change the others had seen). The handlers
run on viser's event loop, one message at a time.
"""

from __future__ import annotations

import inspect
import logging
import threading
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any

import viser
from viser import _messages

log = logging.getLogger(__name__)

THIS_TAB = "**Command:** this tab commands"
OTHER_TAB = "**Command:** another tab commands; this one watches"
NO_TAB = "**Command:** no tab yet (Take control, Enable or a mode button claims it)"


@dataclass(slots=True)
class _Tab:
    role: Any  # the tab's own markdown line
    take_over: Any  # its Take over button


class CommandSeat:
    """Which tab of ``server`` commands.

    Args:
        server: the viser server.
        order: where the per-tab line and Take over button go in the panel.
    """

    def __init__(self, server: viser.ViserServer, order: float) -> None:
        self.server = server
        self.order = order
        self.commander: int | None = None  # the commanding client's id
        self.on_take_over: Callable[[int], object] = self.hand_to
        self.refused = 0  # changes of watching tabs dropped by the guard
        self.ignored = 0  # presses of watching tabs refused by claim
        self._guarded: dict[str, Any] = {}  # uuid -> handle
        self._tabs: dict[int, _Tab] = {}
        self._lock = threading.RLock()
        server.on_client_connect(self._on_connect)
        server.on_client_disconnect(self._on_disconnect)
        self._wrap_updates()

    def claim(self, client_id: int | None) -> bool:
        """Whether ``client_id`` may command; with none commanding, it becomes the commander.
        ``None`` (the console's own code, not a tab) may always."""
        if client_id is None:
            return True
        with self._lock:
            if self.commander is None:
                self.commander = client_id
                self._show()
            if self.commander != client_id:
                self.ignored += 1
                return False
            return True

    def hand_to(self, client_id: int) -> bool:
        """Makes ``client_id`` the commander; False if it was already."""
        with self._lock:
            if self.commander == client_id:
                return False
            log.info("console: tab %s takes over from %s", client_id, self.commander)
            self.commander = client_id
            self._show()
            return True

    def role(self, client_id: int) -> str:
        """The line shown in ``client_id``'s tab."""
        if self.commander is None:
            return NO_TAB
        return THIS_TAB if self.commander == client_id else OTHER_TAB

    def guard(self, handles: Iterable[Any]) -> None:
        """Drops a watching tab's changes of ``handles`` (inputs and buttons) while a tab
        commands; with none commanding, every tab may change them."""
        with self._lock:
            for handle in handles:
                self._guarded[handle._impl.uuid] = handle

    # --- viser's callbacks --------------------------------------------------------------------

    def _on_connect(self, client: viser.ClientHandle) -> None:
        cid = client.client_id
        role = client.gui.add_markdown(self.role(cid), order=self.order)
        button = client.gui.add_button(
            "Take over", color="orange", visible=self._offers(cid), order=self.order + 0.1
        )

        @button.on_click
        def _take_over(event: Any) -> None:
            self.on_take_over(cid)

        with self._lock:
            self._tabs[cid] = _Tab(role, button)
            self._show()

    def _on_disconnect(self, client: viser.ClientHandle) -> None:
        with self._lock:
            self._tabs.pop(client.client_id, None)
            if self.commander == client.client_id:
                log.info("console: the commanding tab %s closed", client.client_id)
                self.commander = None
            self._show()

    def _offers(self, client_id: int) -> bool:
        return self.commander is not None and self.commander != client_id

    def _show(self) -> None:
        """Updates every tab's line and Take over button (each assignment is a message)."""
        with self._lock:
            for cid, tab in list(self._tabs.items()):
                if tab.role.content != (text := self.role(cid)):
                    tab.role.content = text
                if tab.take_over.visible != (offer := self._offers(cid)):
                    tab.take_over.visible = offer

    def _wrap_updates(self) -> None:
        handlers = self.server._websock_server._incoming_handlers
        inner = list(handlers.get(_messages.GuiUpdateMessage, []))
        handlers[_messages.GuiUpdateMessage] = [self._filtered(h) for h in inner]

    def _filtered(self, inner: Callable[[Any, Any], Any]) -> Callable[[Any, Any], Any]:
        async def handler(client_id: int, message: _messages.GuiUpdateMessage) -> None:
            handle = self._guarded.get(message.uuid)
            commander = self.commander
            if handle is not None and commander is not None and client_id != commander:
                self.refused += 1
                self._put_back(client_id, handle)
                return
            out = inner(client_id, message)
            if inspect.isawaitable(out):
                await out

        return handler

    def _put_back(self, client_id: int, handle: Any) -> None:
        """Sends the watching tab the shared value (its widget shows what it moved)."""
        if handle._impl.is_button:
            return
        client = self.server.get_clients().get(client_id)
        if client is not None:
            update = _messages.GuiUpdateMessage(handle._impl.uuid, {"value": handle.value})
            client._websock_connection.queue_message(update)


def input_handles(objects: Iterable[Any]) -> list[Any]:
    """The viser inputs and buttons (a ``value`` and a ``disabled``) among the attributes of
    ``objects`` and inside their lists, tuples and dicts, e.g. a panel's."""
    found: dict[int, Any] = {}
    for obj in objects:
        for value in vars(obj).values():
            if isinstance(value, dict):
                candidates = list(value.values())
            elif isinstance(value, list | tuple):
                candidates = list(value)
            else:
                candidates = [value]
            for item in candidates:
                if hasattr(item, "disabled") and hasattr(item, "value") and hasattr(item, "_impl"):
                    found.setdefault(id(item), item)
    return list(found.values())
