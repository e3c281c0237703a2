"""The study's storage, its creation or resumption, and the repair of a killed run.

The study lives in a storage, so that it survives the process: by default a journal file
``DIR/study.log`` (``optuna.storages.JournalStorage`` on a ``JournalFileBackend``: an append-only
log, safe for several processes of one machine), or any SQLAlchemy URL (``sqlite:///x.db``,
``postgresql://user@host/db``) for several hosts. Starting ``omnisurf tune`` again on the same
storage continues the study: the trials finished stay, the count goes on.

A run killed with SIGKILL leaves its running trials RUNNING. With the journal in DIR, only one
``omnisurf tune`` runs on DIR at a time (``DirLock``), so at start every RUNNING trial is a dead
one: it is marked FAIL and its parameters are queued again (``recover``). A database shared by
hosts cannot know that: trials there keep a heartbeat and a trial whose heartbeat stops is
failed and retried by Optuna (``RetryHeartbeatStaleTrialCallback``), by whichever process looks
first.
"""

from __future__ import annotations

import fcntl
import json
import os
from pathlib import Path
from typing import Any

import optuna
from optuna.storages import (
    BaseStorage,
    JournalStorage,
    RDBStorage,
    RetryHeartbeatStaleTrialCallback,
)
from optuna.storages.journal import JournalFileBackend
from optuna.trial import TrialState

from tuning.errors import TuningError
from tuning.scoring import OBJECTIVES

JOURNAL = "study.log"
CONFIG_ATTR = "omnisurf_config"  # the study's record of its space, suite and objective
RETRY_OF = "retry_of"  # a queued trial's user attribute: the number of the dead trial it redoes
ERROR_ATTR = "error"  # a failed trial's user attribute: why a run could not run
HEARTBEAT_S = 20  # a database trial's heartbeat period [s]
GRACE_S = 90  # silence after which a database trial is taken for dead [s]


class DirLock:
    """An exclusive lock on ``DIR/tune.lock`` for one ``omnisurf tune`` at a time on DIR.

    The kernel releases it when the holder dies, SIGKILL included, so a lock is never stale.
    """

    def __init__(self, out: Path) -> None:
        out.mkdir(parents=True, exist_ok=True)
        self.path = out / "tune.lock"
        self._fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(self._fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(self._fd)
            raise TuningError(
                f"{out} is in use by another omnisurf tune or sweep (it holds {self.path})"
            ) from None

    def close(self) -> None:
        os.close(self._fd)


def open_storage(out: Path, url: str | None, repair: bool = False) -> BaseStorage:
    """The journal ``out/study.log`` (``url`` None), or the database at ``url``.

    Args:
        repair: cut what a kill left in the journal (``repair_journal``); only the process
            that holds ``DirLock`` and before any worker starts.

    Raises:
        TuningError: a URL SQLAlchemy cannot open (the message names the URL without its
            password).
    """
    if url is None:
        journal = out / JOURNAL
        if repair:
            repair_journal(journal)
        return JournalStorage(JournalFileBackend(str(journal)))
    try:
        return RDBStorage(
            url,
            heartbeat_interval=HEARTBEAT_S,
            grace_period=GRACE_S,
            heartbeat_stale_trial_callback=RetryHeartbeatStaleTrialCallback(max_retry=2),
        )
    except Exception as exc:  # SQLAlchemy's errors: a bad URL, a missing driver, no server
        raise TuningError(f"--storage {_safe_url(url)}: cannot open it: {exc}") from None


def repair_journal(journal: Path) -> None:
    """Cuts a last line a kill left half-written, and the lock file a kill left behind.

    Only called while ``DirLock`` is held, so no other process is writing the journal.
    """
    lock = Path(f"{journal}.lock")
    if lock.is_symlink() or lock.exists():
        lock.unlink()
    if not journal.exists():
        return
    with journal.open("rb+") as f:
        data = f.read()
        if data and not data.endswith(b"\n"):
            f.truncate(data.rfind(b"\n") + 1)


def open_study(
    storage: BaseStorage,
    name: str,
    config: dict[str, Any] | None,
    multi: bool,
    sampler_seed: int | None = None,
) -> optuna.Study:
    """Creates the study, or loads it to continue; refuses one made for another config.

    Args:
        storage: from ``open_storage``.
        name: the study's name in the storage.
        config: the space, suite, objective and weights; stored with a new study and compared
            with a resumed one's (None: a worker's, that joins the study as it is).
        multi: three objectives (a Pareto front) instead of the weighted score.
        sampler_seed: the TPE sampler's seed (None: random).

    Raises:
        TuningError: the storage holds a study of that name made for another config.
    """
    directions = [optuna.study.StudyDirection.MINIMIZE] * (len(OBJECTIVES) if multi else 1)
    # Constraints are the trials' own (``Trial.set_constraint``, tuning.trial_loop): Optuna 5
    # reads them from each trial, in place of a sampler's ``constraints_func``.
    sampler = optuna.samplers.TPESampler(seed=sampler_seed, multivariate=True)
    pruner: optuna.pruners.BasePruner = (
        optuna.pruners.NopPruner() if multi else optuna.pruners.MedianPruner(n_warmup_steps=0)
    )
    try:
        study = optuna.create_study(
            storage=storage,
            study_name=name,
            directions=directions,
            sampler=sampler,
            pruner=pruner,
            load_if_exists=True,
        )
    except ValueError as exc:
        raise TuningError(f"study {name!r}: {exc}") from None
    if len(study.directions) != len(directions):
        raise TuningError(
            f"study {name!r} in this storage has {len(study.directions)} objective(s); "
            f"{'--multi' if multi else 'without --multi'} needs {len(directions)}: "
            "use the same --multi, another --study or another --out"
        )
    if config is None:
        return study
    stored = study.user_attrs.get(CONFIG_ATTR)
    text = json.dumps(config, sort_keys=True)
    if stored is None:
        study.set_user_attr(CONFIG_ATTR, text)
    elif stored != text:
        changed = sorted(k for k, v in json.loads(stored).items() if config.get(k) != v)
        raise TuningError(
            f"study {name!r} in this storage was made with another {', '.join(changed)}: "
            "pass the same files to continue it, or use another --study or --out"
        )
    return study


def recover(study: optuna.Study) -> list[int]:
    """Fails the RUNNING trials of a killed run and queues their parameters again, and those of
    trials an earlier stop (Ctrl-C) failed between two runs.

    Only for the journal in DIR, under ``DirLock``. Returns the numbers of the trials redone.
    """
    trials = study.get_trials(deepcopy=False)
    redone = {t.user_attrs.get(RETRY_OF) for t in trials}
    dead = []
    for trial in trials:
        if trial.state == TrialState.RUNNING:
            study._storage.set_trial_state_values(trial._trial_id, state=TrialState.FAIL)
        elif trial.state != TrialState.FAIL or ERROR_ATTR in trial.user_attrs:
            continue
        if trial.number not in redone and trial.params:
            study.enqueue_trial(trial.params, user_attrs={RETRY_OF: trial.number})
            dead.append(trial.number)
    return dead


def counted(study: optuna.Study) -> int:
    """Trials that count towards ``--trials``: finished (complete, pruned, or failed because a
    run could not run) and running. A trial failed because its process died does not: its
    parameters are queued again."""
    n = 0
    for t in study.get_trials(deepcopy=False):
        if t.state in (TrialState.COMPLETE, TrialState.PRUNED, TrialState.RUNNING) or (
            t.state == TrialState.FAIL and ERROR_ATTR in t.user_attrs
        ):
            n += 1
    return n


def _safe_url(url: str) -> str:
    head, at, tail = url.rpartition("@")
    if not at:
        return url
    scheme, sep, rest = head.partition("://")
    user = rest.split(":", 1)[0]
    return f"{scheme}{sep}{user}:***@{tail}" if ":" in rest else url
