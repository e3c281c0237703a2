"""The Tuning panel loads a parameter file (the best.toml of ``omnisurf tune``) by path or by
upload and sends it as one parameter change: a real simulated controller (``omnisurf controller
--target sim`` in a subprocess) accepts it or refuses it whole, as it does any change."""

from __future__ import annotations

from pathlib import Path

import pytest

from console.tuning import file_overrides
from tests.console.conftest import Rig

BEST = """# omnisurf tune: trial 7, score 2.5.
[controller.admittance]
mass = 0.85
damping = 112.5

[controller.alignment]
gain_ref = 1.8
"""


def test_a_file_is_read_as_dotted_keys_under_its_controller_table() -> None:
    assert file_overrides(BEST.encode()) == {
        "admittance.mass": 0.85,
        "admittance.damping": 112.5,
        "alignment.gain_ref": 1.8,
    }
    assert file_overrides(b"force_setpoint = 20.0\n") == {"force_setpoint": 20.0}
    for bad, why in [(b"x = = 1", "not valid TOML"), (b"", "no parameter"), (b"\xff", "UTF-8")]:
        with pytest.raises(ValueError, match=why):
            file_overrides(bad)


def test_a_best_toml_loaded_by_path_is_accepted_and_in_force(rig: Rig, tmp_path: Path) -> None:
    panel = rig.app.tuning
    assert not panel.load_button.disabled and not panel.file_path.disabled
    path = tmp_path / "best.toml"
    path.write_text(BEST)
    panel.file_path.value = str(path)
    reply = panel.load_file(panel.file_path.value)
    assert reply is not None and reply.ok, reply
    assert panel.result == f"**loaded {path}:** 3 parameter(s) accepted"
    params = rig.params()
    assert params["admittance"]["mass"] == 0.85
    assert params["admittance"]["damping"] == 112.5
    assert params["alignment"]["gain_ref"] == 1.8
    assert panel.input("admittance.damping").value == 112.5  # the panel re-read them
    assert panel.changes() == {}


def test_an_uploaded_file_goes_the_same_way(rig: Rig) -> None:
    panel = rig.app.tuning
    assert not panel.upload_button.disabled
    reply = panel.load_bytes(b"[controller.admittance]\ndamping = 95.0\n", "upload.toml")
    assert reply is not None and reply.ok, reply
    assert rig.params()["admittance"]["damping"] == 95.0


def test_a_value_the_controller_refuses_changes_nothing(rig: Rig, tmp_path: Path) -> None:
    panel = rig.app.tuning
    before = rig.params()
    path = tmp_path / "bad.toml"
    path.write_text("[controller]\nforce_setpoint = 20.0\n[controller.admittance]\nmass = -1.0\n")
    reply = panel.load_file(str(path))
    assert reply is not None and not reply.ok
    assert "admittance.mass" in reply.reason
    assert panel.result == f"**refused {path}:** {reply.reason}"
    assert rig.params() == before  # all or nothing: the setpoint did not pass either


def test_a_start_only_key_in_the_file_is_refused_by_the_controller(
    rig: Rig, tmp_path: Path
) -> None:
    before = rig.params()
    path = tmp_path / "limits.toml"
    path.write_text("tool_max_speed = 0.3\n[admittance]\nmass = 1.0\n")
    reply = rig.app.tuning.load_file(str(path))
    assert reply is not None and not reply.ok
    assert "tool_max_speed" in reply.reason
    assert rig.params() == before


def test_a_missing_or_broken_file_is_not_sent(rig: Rig, tmp_path: Path) -> None:
    panel = rig.app.tuning
    assert panel.load_file(str(tmp_path / "none.toml")) is None
    assert panel.result.startswith("**not loaded:** cannot read")
    (tmp_path / "broken.toml").write_text("mass = = 2\n")
    assert panel.load_file(str(tmp_path / "broken.toml")) is None
    assert "not valid TOML" in panel.result
