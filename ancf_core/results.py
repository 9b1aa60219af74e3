"""Results of a run: outputs by name in a numpy structured array, and their files."""

from __future__ import annotations

import json
import platform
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
        which a later run into the folder removes first (:mod:`ancf_core.outfolder`).
        """
        from ancf_core.scene import dump_scene

        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        write_csv(out / "results.csv", self.data)
        written = ["results.csv"]
        if self.scene is not None:
            (out / "scene.toml").write_text(dump_scene(self.scene))
            written.append("scene.toml")
        info = {**self.run_info(), "written": [*written, "run.json", *also]}
        (out / "run.json").write_text(json.dumps(info, indent=2, default=str))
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


def write_csv(path, data: np.ndarray) -> None:
    """Write a structured array as CSV: a header of its field names, 12 significant digits."""
    names = data.dtype.names
    columns = np.column_stack([data[n] for n in names])
    np.savetxt(path, columns, delimiter=",", header=",".join(names), comments="", fmt="%.12g")


def structured(names, columns) -> np.ndarray:
    """Structured float array with the given field names from equally long columns."""
    data = np.zeros(len(columns[0]), dtype=[(n, float) for n in names])
    for n, c in zip(names, columns):
        data[n] = c
    return data
