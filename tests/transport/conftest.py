"""Fixtures of the transport tests."""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from tests.transport.service.service_rig import Rig, running_rig


@pytest.fixture
def rig() -> Iterator[Rig]:
    """A controller service in this process with a first console "c1" (see service_rig)."""
    yield from running_rig()
