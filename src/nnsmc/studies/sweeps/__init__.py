"""Parameter sweeps and robustness studies: a sweep file expands into runs (spec.py), each run is a
pure function of its configuration (runner.py), executed by a local process pool or a Dask cluster
(executors.py), written row by row as it finishes and gathered into one tidy table (store.py), and
summarized in figures and a Markdown report (report.py)."""

from .spec import Run, Sweep

__all__ = ["Run", "Sweep"]
