"""Runs as Ray tasks, on a local Ray instance or a cluster (``--ray ADDRESS``).

``ADDRESS``:

- ``local``: starts a Ray instance in this process for this command, ``num_cpus`` CPUs, no
  dashboard. It stays on loopback and tries no outside address: the node takes 127.0.0.1
  instead of asking the route to a public resolver (``RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER=0``,
  Ray's single-host mode), usage statistics are off, and the cloud-metadata probe of Ray's
  head process goes to a closed loopback proxy (``http_proxy``; loopback itself is exempt)
  instead of 169.254.169.254;
- ``auto``: the cluster this host has joined (``RAY_ADDRESS``, or the address file a
  ``ray start`` leaves in ``/tmp/ray``), or, with none, a local instance as ``local``;
- anything else: a cluster's address (``HOST:6379`` of a ``ray start --head``, or
  ``ray://HOST:10001``), taken as it is.

A task runs one scenario run (``tuning.runs.run_one``) and gives back its metrics and the
scenario as run; the caller writes them into DIR, so hosts need no shared folder. Every host
needs the project installed at the same version and the scenario files at the same paths (the
suite's files are named by absolute path: a shared checkout, or the same one on every host).
"""

from __future__ import annotations

import dataclasses
import os
import sys
import tempfile
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

from tuning.errors import TuningError
from tuning.executor import Job
from tuning.runs import RunOutcome, run_one
from tuning.suite import RunSpec

LOCAL_ENV = {
    "RAY_USAGE_STATS_ENABLED": "0",
    "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER": "0",  # single host: the node on 127.0.0.1
    "http_proxy": "http://127.0.0.1:9",  # closed: what would leave the host fails at once
    "https_proxy": "http://127.0.0.1:9",
    "HTTP_PROXY": "http://127.0.0.1:9",
    "HTTPS_PROXY": "http://127.0.0.1:9",
    "no_proxy": "127.0.0.1,localhost,::1",
    "NO_PROXY": "127.0.0.1,localhost,::1",
}
OBJECT_STORE_BYTES = 100 * 1024 * 1024  # outcomes are a few kB: keep /dev/shm for the runs


def joined_cluster() -> bool:
    """This host has joined a Ray cluster: ``RAY_ADDRESS`` is set, or a ``ray start`` left its
    address file. Looked at without Ray, which would ask the network for this host's address."""
    current = Path(tempfile.gettempdir()) / "ray" / "ray_current_cluster"
    return bool(os.environ.get("RAY_ADDRESS")) or current.is_file()


def connect(address: str, num_cpus: int | None = None) -> str:
    """Joins or starts Ray as ``address`` says (module docstring); returns what it did.

    Ray is imported here, after the local instance's environment is set: Ray reads it when it
    is imported (its single-host mode is a constant of its own).

    Raises:
        TuningError: the address cannot be reached, or Ray was imported before a local start.
    """
    if address == "auto":
        address = "auto" if joined_cluster() else "local"
    if address == "local":
        if "ray" in sys.modules and os.environ.get("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER") != "0":
            raise TuningError("--ray local: Ray was imported before its local environment was set")
        os.environ.update(LOCAL_ENV)  # read by Ray's import, inherited by its processes
        import ray

        if ray.is_initialized():
            return "ray: already running"
        ray.init(
            num_cpus=num_cpus or os.cpu_count() or 1,
            include_dashboard=False,
            log_to_driver=False,
            object_store_memory=OBJECT_STORE_BYTES,
        )
        return f"ray: started a local instance ({_cpus()} CPUs)"
    import ray

    if ray.is_initialized():
        return "ray: already connected"
    try:
        ray.init(address=address, log_to_driver=False)
    except (ConnectionError, ValueError, RuntimeError) as exc:
        raise TuningError(f"--ray {address}: cannot join the cluster: {exc}") from None
    return f"ray: joined {address} ({_cpus()} CPUs)"


def cpus() -> int:
    """CPUs of the cluster now (at least 1)."""
    return _cpus()


def _cpus() -> int:
    import ray

    return max(1, int(ray.cluster_resources().get("CPU", 1)))


def shutdown() -> None:
    """Leaves the cluster, or stops the local instance this process started."""
    if "ray" in sys.modules:
        import ray

        if ray.is_initialized():
            ray.shutdown()


class RayExecutor:
    """Scenario runs as Ray tasks, one CPU each (the run's world process shares it).

    Args:
        world: ``sim.headless`` world mode of every run.
    """

    def __init__(self, world: str = "process") -> None:
        import ray  # after connect(): Ray is imported there

        self._ray = ray
        self.world = world
        self._task = ray.remote(num_cpus=1)(run_one)

    def run(self, spec: RunSpec, params: dict[str, Any]) -> RunOutcome:
        return _from_driver(self._ray.get(self._task.remote(spec, params, self.world)))

    def map(self, jobs: Sequence[Job]) -> Iterator[tuple[int, RunOutcome]]:
        """Each job's index and outcome, in the order they finish."""
        pending = {self._task.remote(s, p, self.world): i for i, (s, p) in enumerate(jobs)}
        while pending:
            done, _ = self._ray.wait(list(pending), num_returns=1)
            for ref in done:
                yield pending.pop(ref), _from_driver(self._ray.get(ref))

    def close(self) -> None:
        pass


def _from_driver(outcome: RunOutcome) -> RunOutcome:
    """The outcome with this (driving) process named beside the one that ran it."""
    return dataclasses.replace(outcome, where={**outcome.where, "driver_pid": os.getpid()})
