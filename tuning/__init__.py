"""Tuning the control law for a new surface or tool: Optuna studies over a suite of scenarios
(``omnisurf tune``) and Cartesian sweeps (``omnisurf sweep``), on this machine's cores or on a
Ray cluster. ``docs/tuning.md`` says how to use them.

The law's parameters are checked by the controller itself (``controller.params.with_overrides``),
the runs are the simulator's headless runs (``sim.headless``), and their figures are
``analysis.metrics``: this package only searches, schedules and reports.
"""

from tuning.errors import TuningError

__all__ = ["TuningError"]
