"""``omnisurf tune --ray auto`` on a local Ray instance: the study runs to the end, each trial's
runs ran as Ray tasks and wrote their outputs back to DIR, those outputs are what the storage
recorded, and Ray connected to nothing but loopback."""

from __future__ import annotations

import json
import re
import shutil
import tomllib
from pathlib import Path

import optuna
from optuna.storages import JournalStorage
from optuna.storages.journal import JournalFileBackend
from optuna.trial import TrialState

from tests.tuning.conftest import INLINE, run_omnisurf
from tuning.scoring import OBJECTIVES, score_run, summarize
from tuning.space import load_space

INET = re.compile(
    r'connect\(\d+, \{sa_family=AF_INET6?, .*?(?:inet_addr|inet_pton)\((?:AF_INET6, )?"([^"]+)"'
)


def test_a_ray_study_matches_the_storage_and_stays_on_loopback(
    tmp_path: Path, small_suite: tuple[Path, Path]
) -> None:
    suite, _ = small_suite
    out = tmp_path / "study"
    args = [
        "tune",
        suite,
        "--trials",
        "3",
        "--out",
        out,
        "--ray",
        "auto",
        "--workers",
        "2",
        *INLINE,
    ]
    strace = shutil.which("strace")
    trace = tmp_path / "connect.trace"
    # every connect() of every process of the command, Ray's included
    prefix = (
        () if strace is None else (strace, "-f", "-qq", "-e", "trace=connect", "-o", str(trace))
    )
    done = run_omnisurf(*args, prefix=prefix)
    assert done.returncode == 0, done.stderr[-3000:]
    assert "ray: started a local instance (2 CPUs)" in done.stderr
    study = optuna.load_study(
        study_name="omnisurf",
        storage=JournalStorage(JournalFileBackend(str(out / "study.log"))),
    )
    finished = study.get_trials(states=(TrialState.COMPLETE, TrialState.PRUNED))
    assert len(finished) == 3
    weights = load_space(suite / "space.toml").weights
    for trial in finished:
        folder = out / "trials" / f"{trial.number:04d}"
        assert tomllib.loads((folder / "params.toml").read_text()) == trial.params
        scores = []
        for run in sorted(p for p in folder.iterdir() if p.is_dir()):
            metrics = json.loads((run / "metrics.json").read_text())
            score = score_run(run.name, metrics)
            assert trial.user_attrs[f"run:{run.name}"] == score.as_record()
            where = json.loads((run / "run.json").read_text())
            assert where["pid"] != where["driver_pid"]  # a Ray worker ran it, not the driver
            scores.append(score)
        if trial.state == TrialState.COMPLETE:
            summary = summarize(scores, weights)
            assert trial.values == [summary.score]
            assert set(trial.constraints) == {"contact_losses", "faults", "runs_without_contact"}
        assert all(k in trial.user_attrs[f"run:{scores[0].name}"] for k in OBJECTIVES)
    if strace is not None:
        addresses = set(INET.findall(trace.read_text()))
        outside = {a for a in addresses if not _loopback(a)}
        assert addresses and outside == set(), outside


def _loopback(address: str) -> bool:
    return address.startswith(("127.", "::ffff:127.")) or address in ("::1", "0.0.0.0", "::")
