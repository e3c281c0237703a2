"""A confirmation asked in one tab: a viser modal with a text, Confirm and Cancel.

The modal is a ``client.gui`` element, so only the tab that asked sees it; either button closes
it, and Confirm then runs the action with the click's event (the action checks who may act).
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any

import viser


def ask(
    client: viser.ClientHandle,
    title: str,
    text: str,
    on_confirm: Callable[[Any], None],
    confirm_label: str = "Confirm",
) -> Any:
    """Shows ``title`` and ``text`` (markdown) in ``client``'s tab; Confirm runs
    ``on_confirm(event)`` once. Returns the modal handle."""
    closed = threading.Lock()  # the first click closes; a second one finds the lock taken

    with client.gui.add_modal(title) as modal:
        client.gui.add_markdown(text)
        confirm = client.gui.add_button(confirm_label, color="red")
        cancel = client.gui.add_button("Cancel")

    def close() -> bool:
        if not closed.acquire(blocking=False):
            return False
        modal.close()
        return True

    @confirm.on_click
    def _confirm(event: Any) -> None:
        if close():
            on_confirm(event)

    @cancel.on_click
    def _cancel(event: Any) -> None:
        close()

    return modal
