"""``omnisurf tune`` end to end on the small suite: a study with held-out scenarios reports them
next to the defaults; a study killed with SIGKILL continues with the same --out; two workers
share one storage without running past --trials."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import tomllib
from pathlib import Path

import optuna
from optuna.storages import JournalStorage
from optuna.storages.journal import JournalFileBackend
from optuna.trial import TrialState

from controller.params import ControllerParams, load_params_file
from tests.tuning.conftest import INLINE, REPO, omnisurf, run_omnisurf, wait_for


def _study(out: Path) -> optuna.Study:
    storage = JournalStorage(JournalFileBackend(str(out / "study.log")))
    return optuna.load_study(study_name="omnisurf", storage=storage)


def _states(out: Path) -> dict[str, int]:
    trials = _study(out).get_trials(deepcopy=False)
    return {s.name: sum(t.state == s for t in trials) for s in TrialState}


def test_a_study_reports_the_held_out_runs_next_to_the_defaults(
    tmp_path: Path, small_suite: tuple[Path, Path]
) -> None:
    suite, held = small_suite
    out = tmp_path / "study"
    holdout = f"{held / 'dome_spiral.toml'},{held / 'cylinder_raster.toml'}"
    done = run_omnisurf(
        "tune", suite, "--trials", "3", "--out", out, "--holdout", holdout, "--seed", "2", *INLINE
    )
    assert done.returncode == 0, done.stderr[-3000:]
    report = (out / "report.md").read_text()
    assert report in done.stdout  # printed too
    assert "| | tuning: defaults | tuning: best | held-out: defaults | held-out: best |" in report
    assert "Held-out runs (never seen by the tuner): dome_spiral-s4, cylinder_raster-s5" in report
    assert "On the held-out runs: the tuned parameters" in report
    row = next(line for line in report.splitlines() if line.startswith("| force RMSE [N]"))
    cells = [c.strip() for c in row.strip("|").split("|")[1:]]
    assert len(cells) == 4 and all(float(c) > 0 for c in cells)  # every column measured
    # the held-out figures were run here, and only there: the trials never ran them
    for name in ("dome_spiral-s4", "cylinder_raster-s5"):
        assert (out / "eval" / "defaults" / name / "metrics.json").is_file()
        assert (out / "eval" / "best" / name / "metrics.json").is_file()
    assert not list((out / "trials").glob("*/dome_spiral-s4"))
    held_defaults = [
        json.loads((out / "eval" / "defaults" / n / "metrics.json").read_text())["force_rmse_n"]
        for n in ("dome_spiral-s4", "cylinder_raster-s5")
    ]
    assert cells[2] == f"{sum(held_defaults) / 2:.3f}"
    # best.toml: a [controller] table of the tuned keys that load_params_file takes as it is
    best = tomllib.loads((out / "best.toml").read_text())
    assert set(best) == {"controller"} and set(best["controller"]["admittance"]) == {
        "damping",
        "mass",
    }
    params = load_params_file(out / "best.toml", ControllerParams())
    assert params.admittance.damping == best["controller"]["admittance"]["damping"]
    for picture in ("history.png", "slice.png"):
        assert (out / picture).stat().st_size > 1000
    assert _states(out)["COMPLETE"] + _states(out)["PRUNED"] == 3


def test_a_killed_study_continues_with_the_same_out(
    tmp_path: Path, small_suite: tuple[Path, Path]
) -> None:
    suite, _ = small_suite
    out = tmp_path / "study"
    args = ["tune", suite, "--trials", "3", "--out", out, "--seed", "5", *INLINE]
    child = subprocess.Popen(
        omnisurf(*args), cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )
    try:
        wait_for(
            "a complete trial in the journal",
            lambda: (out / "study.log").exists() and _states(out)["COMPLETE"] >= 1,
            600.0,
        )
    finally:
        child.send_signal(signal.SIGKILL)
        child.wait(30)
    before = {t.number: t.values for t in _study(out).get_trials(states=(TrialState.COMPLETE,))}
    running = [t.number for t in _study(out).get_trials(states=(TrialState.RUNNING,))]
    assert before and len(before) < 3, before
    done = run_omnisurf(*args)
    assert done.returncode == 0, done.stderr[-3000:]
    study = _study(out)
    after = {t.number: t.values for t in study.get_trials(states=(TrialState.COMPLETE,))}
    assert {n: after[n] for n in before} == before  # no completed trial lost or redone
    finished = study.get_trials(states=(TrialState.COMPLETE, TrialState.PRUNED))
    assert len(finished) == 3  # the count went on from where the kill left it
    assert min(t.number for t in finished if t.number not in before) > max(before)
    for number in running:  # the trial the kill cut is failed and its parameters run again
        assert study.trials[number].state == TrialState.FAIL
        retry = [t for t in study.trials if t.user_attrs.get("retry_of") == number]
        assert retry and retry[0].params == study.trials[number].params
        assert f"trial(s) {number}" in done.stderr
    assert (out / "report.md").is_file()


def test_two_workers_share_one_storage_and_stop_at_the_count(
    tmp_path: Path, small_suite: tuple[Path, Path]
) -> None:
    suite, _ = small_suite
    out = tmp_path / "study"
    done = run_omnisurf("tune", suite, "--trials", "4", "--out", out, "--workers", "2", *INLINE)
    assert done.returncode == 0, done.stderr[-3000:]
    states = _states(out)
    assert states["COMPLETE"] + states["PRUNED"] == 4 and states["RUNNING"] == 0
    assert len(_study(out).trials) == 4  # never past --trials
    pids = {json.loads(p.read_text())["pid"] for p in (out / "trials").glob("*/*/run.json")}
    assert len(pids) == 2 and os.getpid() not in pids  # two worker processes ran the trials
