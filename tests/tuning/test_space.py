"""A search space is checked against the controller's own ranges before any run: an unknown key,
a start-only safety key or a range the controller would refuse is an error naming the key; a
good space only ever proposes values the controller takes."""

from __future__ import annotations

from pathlib import Path

import optuna
import pytest

from controller.params import ControllerParams, with_overrides
from tests.tuning.conftest import run_omnisurf
from tuning.errors import TuningError
from tuning.space import load_space


def _space(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "space.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize(
    ("line", "message"),
    [
        (
            '"admittance.damping" = { low = 40.0, high = 20000.0, log = true }',
            "high = 20000.0 is outside what the controller allows",
        ),
        ('"admittance.spring" = { low = 1.0, high = 2.0 }', "unknown parameter 'spring'"),
        ('"tool_max_speed" = { low = 0.05, high = 0.2 }', "set at start only"),
        ('"contact.force_limit" = { low = 30.0, high = 45.0 }', "set at start only"),
        ('"admittance.mass" = { low = 2.0, high = 1.0 }', "low = 2.0 must be below high"),
        ('"admittance.mass" = { low = 0.0, high = 1.0, log = true }', "log = true needs low > 0"),
        ('"tare_readings" = { low = 100.5, high = 900 }', "expected an integer"),
        ('"alignment.feedforward" = { low = 0, high = 1 }', "not a number (bool)"),
        ('"weights" = { choices = ["operator_base", "nobody"] }', "choices[1] = 'nobody'"),
        ('"admittance.mass" = { low = 0.5, high = 1.0, spread = 2 }', "unknown field(s)"),
    ],
)
def test_a_bad_space_is_refused_naming_the_key(tmp_path: Path, line: str, message: str) -> None:
    with pytest.raises(TuningError) as caught:
        load_space(_space(tmp_path, f"[space]\n{line}\n"))
    key = line.split("=", 1)[0].strip().strip('"')
    assert key in str(caught.value)
    assert message in str(caught.value)


def test_the_cross_checks_of_two_tuned_keys_are_applied_at_their_ends(tmp_path: Path) -> None:
    text = (
        '[space]\n"alignment.gain_min" = { low = 1.0, high = 5.0 }\n'
        '"alignment.gain_max" = { low = 0.5, high = 4.5 }\n'
    )
    with pytest.raises(TuningError, match="gain_min"):
        load_space(_space(tmp_path, text))


def test_every_proposed_value_is_one_the_controller_takes(tmp_path: Path) -> None:
    space = load_space(
        _space(
            tmp_path,
            "[space]\n"
            '"admittance.damping" = { low = 40.0, high = 200.0, log = true }\n'
            "admittance.mass = { low = 0.3, high = 2.0 }\n"  # a dotted key: a nested table
            '"tare_readings" = { low = 250, high = 2000, step = 250 }\n'
            '"weights" = { choices = ["operator_base", "shared_base"] }\n'
            "[objective]\ntilt_rms_deg = 1.0\n",
        )
    )
    assert space.keys == ["admittance.damping", "admittance.mass", "tare_readings", "weights"]
    assert space.weights["tilt_rms_deg"] == 1.0 and space.weights["force_rmse_n"] == 1.0
    study = optuna.create_study(sampler=optuna.samplers.RandomSampler(seed=3))
    for _ in range(30):
        params = space.suggest(study.ask())
        assert 40.0 <= params["admittance.damping"] <= 200.0
        assert params["tare_readings"] % 250 == 0 and isinstance(params["tare_readings"], int)
        with_overrides(ControllerParams(), params)  # never refused


def test_the_command_exits_2_naming_the_key_before_any_run(
    tmp_path: Path, small_suite: tuple[Path, Path]
) -> None:
    suite, _ = small_suite
    for line, key in [
        ('"force_cutoff_hz" = { low = 0.5, high = 60.0 }', "force_cutoff_hz"),
        ('"admittance.stiffness" = { low = 1.0, high = 2.0 }', "admittance.stiffness"),
    ]:
        space = _space(tmp_path, f"[space]\n{line}\n")
        out = tmp_path / f"out-{key}"
        done = run_omnisurf("tune", suite, "--space", space, "--trials", "2", "--out", out)
        assert done.returncode == 2, done.stderr
        assert key in done.stderr and "error:" in done.stderr
        assert not out.exists()  # refused before the study's folder, before any run
