"""The Tuning panel against a real simulated controller (``omnisurf controller --target sim`` in a
subprocess) and a real ConsoleApp; the panel's apply function is called directly (no browser)."""

from __future__ import annotations

from console.tuning import PRESETS, weights_option
from tests.console.conftest import Rig


def test_panel_is_filled_from_the_description(rig: Rig) -> None:
    panel = rig.app.tuning
    params = rig.params()
    assert panel.input("admittance.mass").value == params["admittance"]["mass"]
    assert panel.input("admittance.damping").value == params["admittance"]["damping"]
    assert panel.input("alignment.gain_ref").value == params["alignment"]["gain_ref"]
    assert panel.input("base.normal_speed_limit").value == params["base"]["normal_speed_limit"]
    for i in range(3):
        assert (
            panel.input("base.acceleration_limit", i).value
            == params["base"]["acceleration_limit"][i]
        )
    assert panel.input("force_setpoint").value == params["force_setpoint"]
    assert panel.weights.value == weights_option(params["weights"]) == "operator_base (eq. 11)"
    assert panel.changes() == {}
    assert panel.apply() is None and panel.result == "nothing changed"
    # the surfaces of the default scenario (pipe_brushing) were drawn too
    assert rig.app.view.surface_notes == [] and rig.app.view._surface_nodes


def test_a_good_change_is_accepted_and_in_force(rig: Rig) -> None:
    panel = rig.app.tuning
    panel.input("admittance.mass").value = 1.2
    panel.input("base.acceleration_limit", 2).value = 0.4
    panel.weights.value = next(o for o, name in PRESETS.items() if name == "shared_base")
    assert panel.changes() == {
        "admittance.mass": 1.2,
        "base.acceleration_limit": [0.25, 0.25, 0.4],
        "weights": "shared_base",
    }
    reply = panel.apply()
    assert reply is not None and reply.ok, reply
    assert panel.result.startswith("**accepted:**")
    assert panel.message.content == panel.result
    params = rig.params()
    assert params["admittance"]["mass"] == 1.2
    assert params["base"]["acceleration_limit"] == [0.25, 0.25, 0.4]
    assert params["weights"] == [100.0] * 3 + [1.0] * 6
    assert panel.params == params and panel.changes() == {}  # the panel re-read them


def test_a_bad_change_is_refused_and_nothing_changes(rig: Rig) -> None:
    panel = rig.app.tuning
    before = rig.params()
    panel.input("admittance.mass").value = -1.0
    panel.input("force_setpoint").value = 20.0  # all or nothing: this one must not pass either
    reply = panel.apply()
    assert reply is not None and not reply.ok
    assert "admittance.mass" in reply.reason
    assert panel.result == f"**refused:** {reply.reason}"
    assert "admittance.mass" in panel.message.content
    assert rig.params() == before
