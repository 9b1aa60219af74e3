"""Measured motion for identification (``ancf identify --data``): the CSV read and checked
against a scene's outputs, and ``--sigma`` settings parsed. No model is built here."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from ancf_core.scene.messages import SceneError, suggestion


def read_measurements(path, scene=None) -> np.ndarray:
    """A measured CSV as a structured array: a header of column names (``time`` and output
    names), then rows of numbers; lines starting with ``#`` are comments. With ``scene``, the
    columns are checked against its outputs (:func:`check_data`). Raises ValueError naming the
    file and the problem."""
    path = Path(path)
    try:
        lines = [ln for ln in path.read_text().splitlines() if ln.strip() and
                 not ln.lstrip().startswith("#")]
    except OSError as err:
        raise ValueError(f"--data {path}: cannot be read ({err.strerror})") from None
    if len(lines) < 2:
        raise ValueError(f"--data {path}: needs a header line and at least one row")
    names = [n.strip() for n in next(csv.reader([lines[0]]))]
    try:
        rows = np.array([[float(x) for x in next(csv.reader([ln]))] for ln in lines[1:]])
    except ValueError as err:
        raise ValueError(f"--data {path}: not a number ({err})") from None
    if rows.ndim != 2 or rows.shape[1] != len(names):
        raise ValueError(f"--data {path}: every row needs {len(names)} values ({', '.join(names)})")
    data = np.zeros(len(rows), dtype=[(n, float) for n in names])
    for i, n in enumerate(names):
        data[n] = rows[:, i]
    if scene is not None:
        check_data(scene, data, str(path))
    return data


def parse_sigma(texts) -> dict[str, float]:
    """``["tip_x=1e-3", ...]`` (``--sigma``) -> ``{"tip_x": 0.001}`` (column units); ValueError
    naming a setting that is not COLUMN=NUMBER."""
    sigma = {}
    for text in texts:
        column, sep, value = text.partition("=")
        try:
            sigma[column.strip()] = float(value)
        except ValueError:
            sep = ""
        if not sep or not column.strip():
            raise ValueError(f"--sigma {text!r}: expected COLUMN=VALUE, e.g. tip_x=1e-3")
    return sigma


def check_data(scene, data, source: str = "data") -> tuple[str, ...]:
    """The measured columns of ``data`` (every field but ``time``) when they are outputs of
    ``scene`` and the times are >= 0 and increasing, the values finite; else SceneError naming
    each problem. No model is built."""
    from ancf_core.model.outputs import output_table

    names = [d.name for d in output_table(scene)][1:]
    fields = data.dtype.names or ()
    problems = []
    if "time" not in fields:
        problems.append(f"{source}: no 'time' column (columns: {', '.join(fields)})")
    columns = tuple(f for f in fields if f != "time")
    for c in columns:
        if c not in names:
            problems.append(f"{source}: column {c!r} is not an output of this scene"
                            f"{suggestion(c, names)}; the outputs are {', '.join(names)}")
    if not columns:
        problems.append(f"{source}: no measured column besides 'time'")
    if "time" in fields:
        t = data["time"]
        if len(t) and (t[0] < 0 or np.any(np.diff(t) <= 0)):
            problems.append(f"{source}: the times must be >= 0 and increasing")
    bad = [f for f in fields if not np.all(np.isfinite(data[f]))]
    if bad:
        problems.append(f"{source}: columns {bad} hold values that are not finite")
    if problems:
        raise SceneError(problems)
    return columns
