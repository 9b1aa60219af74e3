"""Results of a run: outputs by name in a numpy structured array, and their files."""

from __future__ import annotations

import json
import platform
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np


@dataclass(frozen=True)
class Results:
    """Outputs of one simulation.

    Attributes
    ----------
    data : numpy.ndarray
        Structured array, one field per output name (``time`` first), one row per output time.
    units : dict
        Output name -> SI unit.
    e, v : numpy.ndarray
        (n_times, n) nodal coordinates and velocities, for snapshots and post-processing.
    stats : dict
        Solver statistics, CPU and wall times (s).
    failure : str or None
        The solver's reason if the run stopped before ``t_end``.
    scene : Scene
        The scene as run.
    """

    data: np.ndarray
    units: dict
    e: np.ndarray
    v: np.ndarray
    stats: dict = field(default_factory=dict)
    failure: str | None = None
    scene: object = None

    @property
    def names(self) -> tuple[str, ...]:
        """Output names, ``time`` first."""
        return self.data.dtype.names

    def __getitem__(self, name: str) -> np.ndarray:
        if name not in self.data.dtype.names:
            raise KeyError(f"no output {name!r}; outputs are {self.names}")
        return self.data[name]

    def write(self, out_dir, also=()) -> Path:
        """Write results.csv, scene.toml and run.json into ``out_dir`` (created if needed).

        run.json lists the files written (with ``also``, names written beside them, e.g. plots),
        which a later run into the folder removes first (:mod:`ancf_core.run.outfolder`).
        """
        from ancf_core.scene import dump_scene

        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        write_csv(out / "results.csv", self.data)
        written = ["results.csv"]
        if self.scene is not None:
            new_file(out / "scene.toml").write_text(dump_scene(self.scene))
            written.append("scene.toml")
        info = {**self.run_info(), "written": [*written, "run.json", *also]}
        new_file(out / "run.json").write_text(json.dumps(info, indent=2, default=str))
        return out

    def run_info(self) -> dict:
        """Versions, solver statistics and times, for run.json."""
        import casadi
        import scipy

        from ancf_core import __version__

        return {
            "ancf_beam": __version__,
            "python": platform.python_version(),
            "casadi": casadi.__version__,
            "numpy": np.__version__,
            "scipy": scipy.__version__,
            "machine": platform.machine(),
            "processor": platform.processor(),
            "status": ("ok" if self.failure is None else "interrupted"
                       if self.failure.startswith("interrupted") else "failed"),
            "failure": self.failure,
            "t_reached": float(self.data["time"][-1]) if len(self.data) else 0.0,
            "units": self.units,
            "solver": self.stats,
        }


CSV_FORMAT = "%.12g"
"""Every number of results.csv: 12 significant digits, a round trip of the outputs' accuracy."""


def new_file(path) -> Path:
    """``path``, made ready to be written as a new file: a symbolic link there is removed, so
    that writing never goes through it into the file it points at (the user's)."""
    path = Path(path)
    if path.is_symlink():
        path.unlink()
    return path


def write_csv(path, data: np.ndarray) -> None:
    """Write a structured array as CSV: a header of its field names, 12 significant digits."""
    names = data.dtype.names
    columns = np.column_stack([data[n] for n in names])
    np.savetxt(new_file(path), columns, delimiter=",", header=",".join(names), comments="",
               fmt=CSV_FORMAT)


FLUSH_INTERVAL = 0.5
"""Wall time (s) between flushes of a streamed results.csv: a crash loses at most this much of
the run, and a run with a million outputs does not pay one system call per row."""


class ResultsStream:
    """results.csv written row by row while a run computes it, so that a crash, SIGKILL or power
    cut keeps what was done; a ``run.json`` with status ``"running"`` says the file is partial.

    Call it as ``on_output(t, e, v)`` (s, nodal coordinates, velocities): each call evaluates the
    outputs of ``model`` at that state and appends one row. The run's :meth:`Results.write`
    rewrites the files in full at the end (identical rows, final run.json). Leaving the ``with``
    block by any exception records it in run.json (:func:`record_end`).
    """

    def __init__(self, out_dir, model, compiled: bool | str = False):
        from ancf_core.scene import dump_scene

        self.out = Path(out_dir)
        self.model, self.compiled = model, compiled
        self._function = None  # fetched at the first row, once the run has prepared it
        self._u = model.default_u()
        self._file = open(new_file(self.out / "results.csv"), "w", buffering=1 << 16)
        self._file.write(",".join(model.output_names) + "\n")
        self.t_last = None  # s, time of the last row written
        self._flushed = time.perf_counter()
        new_file(self.out / "scene.toml").write_text(dump_scene(model.scene))
        running = {"status": "running", "written": ["results.csv", "scene.toml", "run.json"],
                   "units": {d.name: d.unit for d in model.outputs}}
        new_file(self.out / "run.json").write_text(json.dumps(running, indent=2))

    def __call__(self, t: float, e: np.ndarray, v: np.ndarray) -> None:
        if self._function is None:
            from ancf_core.engine.compiled import outputs_function

            self._function = outputs_function(self.model, self.compiled)
        y = np.asarray(self._function(e, v, t, self._u)).ravel()
        self._file.write(",".join(CSV_FORMAT % x for x in (t, *y)) + "\n")
        self.t_last = float(t)
        if time.perf_counter() - self._flushed > FLUSH_INTERVAL:
            self._file.flush()
            self._flushed = time.perf_counter()

    def close(self) -> None:
        """Flush and close results.csv."""
        self._file.close()

    def __enter__(self) -> "ResultsStream":
        return self

    def __exit__(self, kind, value, trace) -> None:
        self.close()
        if value is not None:
            # stopped before the run could end it (an interrupt while the model was still being
            # prepared, a crash): say so instead of leaving "running" behind
            record_end(self.out, value, t_reached=self.t_last)


def write_run_info(out_dir, written, failure: str | None = None) -> Path:
    """Write a short ``run.json`` into ``out_dir`` for a command whose files are not
    :class:`Results` (``ancf static``): ``status`` (``"ok"``, or ``"interrupted"``/``"failed"``
    from ``failure``, the reason) and the file names ``written``, which a later run into the
    folder may then replace (:mod:`ancf_core.run.outfolder`)."""
    status = ("ok" if failure is None else "interrupted" if failure.startswith("interrupted")
              else "failed")
    info = {"status": status, "failure": failure, "written": list(written)}
    path = new_file(Path(out_dir) / "run.json")
    path.write_text(json.dumps(info, indent=2))
    return path


def record_end(out_dir, err: BaseException, t_reached: float | None = None) -> None:
    """Record in ``out_dir/run.json`` that the run ended by ``err``: status ``"interrupted"``
    (a KeyboardInterrupt; ``failure`` names its signal) or ``"failed"`` (``failure`` is
    ``"<type>: <message>"``). A run.json that already records a failure keeps the first one;
    ``t_reached`` (s), when given, replaces the recorded time. Never raises: it runs while
    another error is on its way to the user, who must see that one."""
    from ancf_core.run.failures import one_line, signal_of

    path = Path(out_dir) / "run.json"
    try:
        info = json.loads(path.read_text()) if path.is_file() else {"written": ["run.json"]}
        if not isinstance(info, dict) or info.get("status") in ("failed", "interrupted"):
            return
        if isinstance(err, KeyboardInterrupt):
            import signal

            name = signal.Signals(signal_of(err)).name
            info.update(status="interrupted",
                        failure=f"interrupted ({name}) before the run returned")
        else:
            info.update(status="failed", failure=one_line(err))
        if t_reached is not None or "t_reached" not in info:
            info["t_reached"] = t_reached
        new_file(path).write_text(json.dumps(info, indent=2, default=str))
    except (OSError, ValueError):
        pass  # an unreadable or unwritable folder: the error itself is still told on stderr


def structured(names, columns) -> np.ndarray:
    """Structured float array with the given field names from equally long columns."""
    data = np.zeros(len(columns[0]), dtype=[(n, float) for n in names])
    for n, c in zip(names, columns):
        data[n] = c
    return data
