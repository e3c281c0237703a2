"""The tuning package's exceptions."""


class TuningError(ValueError):
    """A bad search space, suite, grid, storage or option: the message names the key or file and
    what is allowed. Raised before any run, so a study never starts on a mistake."""


class ExecutorFailed(Exception):
    """A run's executor failed (the world process, a worker process or a Ray task died, the
    code does not import): nothing a trial's parameters did. The study stops; the trial is
    redone at the next start, so a broken machine never uses up the study's trials."""
