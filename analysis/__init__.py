"""The offline analysis of a run, from a headless run or from any recording (a robot's too):
the per-tick run log, metrics, plots, and the run to and from a recording. It never loads
MuJoCo: what only the simulator knows (its truth, the scenario's surfaces) comes in as data."""

from analysis.from_recording import RecordedRun, load_recorded_run, write_recorded_outputs
from analysis.metrics import compute_metrics, measured_metrics
from analysis.plots import write_plots
from analysis.run_log import RunLog
from analysis.to_recording import TickRecorder, headless_recorder

__all__ = [
    "RecordedRun",
    "RunLog",
    "TickRecorder",
    "compute_metrics",
    "headless_recorder",
    "load_recorded_run",
    "measured_metrics",
    "write_plots",
    "write_recorded_outputs",
]
