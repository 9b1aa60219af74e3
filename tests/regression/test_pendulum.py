"""Regression: the paper's pendulum against stored, tolerance-converged results.

::

    pin  o=====================================o  tip     released from rest, horizontal,
       root (0, 0)          L = 1.2 m                     g = 9.81 m/s^2 (Omar & Shabana 2001)

The default scene (embedded ``ancf_core/scene/scenes/pendulum.toml``, 12 shear elements) and its
6-element variant (``examples/scenes/pendulum_6el.toml``) are run with their own solver options
(rtol 1e-6, atol 1e-8) and compared at t = 0, 0.1, ..., 1 s with CSV files in ``data/`` that were
computed with tighter tolerances (``REFERENCE_OVERRIDES``). The files carry their provenance in
'#' comment lines. Regenerate them (and say why in the commit) with::

    PYTHONPATH=. python tests/regression/test_pendulum.py --write

Measured difference between the default and the reference tolerances at the stored times
(rtol 1e-6 / atol 1e-8 vs rtol 1e-9 / atol 1e-11; 2026-12-14), and the reference's own change when
tightened further to rtol 1e-10 / atol 1e-12. The same to two digits whether IDAS starts with
IDACalcIC or from a consistent x' (both versions of ancf_core/engine/integrate.py were measured):

=============  ===============  ===============  ==================
column         12 elements      6 elements       reference vs tighter
=============  ===============  ===============  ==================
tip_x, tip_y   8.3e-9 m         4.2e-8 m         <= 1.3e-10 m
pin_fx, fy     5.4e-4 N         1.1e-3 N         <= 2.7e-6 N
energy_total   1.5e-7 J         2.8e-7 J         <= 7.2e-10 J
=============  ===============  ===============  ==================

The tolerances below are about 20 times the larger (6-element) measured difference, so the test
passes on any machine that integrates the same model to the same accuracy and fails on any change
of the physics, the mesh or the reduced DAE that moves the tip by a micrometre.
"""

from __future__ import annotations

import datetime
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ancf_core.scene import load_scene
from ancf_core.run.simulation import simulate

pytestmark = pytest.mark.regression

ROOT = Path(__file__).resolve().parents[2]
DATA = Path(__file__).resolve().parent / "data"
COLUMNS = ("tip_x", "tip_y", "pin_fx", "pin_fy", "energy_total")
TIMES = tuple(round(0.1 * k, 10) for k in range(11))  # s
REFERENCE_OVERRIDES = ("solver.rtol=1e-9", "solver.atol=1e-11")  # converged: see the docstring
# The compared run: the tolerances the differences in the docstring were measured at (the
# scene defaults), pinned so that the test keeps its micrometre sensitivity if they change.
COMPARED_OVERRIDES = ("solver.rtol=1e-6", "solver.atol=1e-8")
CASES = {
    # stored file: (scene path relative to the repository, None = the embedded default)
    "pendulum_tip.csv": None,
    "pendulum_6el_tip.csv": "examples/scenes/pendulum_6el.toml",
}
TOLERANCE = {  # absolute, ~20 x the measured default-vs-reference difference (docstring)
    "tip_x": 1e-6,  # m; measured 4.2e-8 (6 el), 8.3e-9 (12 el)
    "tip_y": 1e-6,  # m; measured 4.2e-8 (6 el), 3.9e-9 (12 el)
    "pin_fx": 2.5e-2,  # N; measured 1.1e-3 (6 el), 5.4e-4 (12 el), of forces up to 228 N
    "pin_fy": 2.5e-2,  # N; measured 7.0e-4 (6 el), 5.3e-4 (12 el), of forces up to 336 N
    "energy_total": 1e-5,  # J; measured 2.8e-7 (6 el), 1.5e-7 (12 el), of energies up to 60 J
}
WHY = {
    "pendulum_tip.csv": "regression reference of the default scene (the paper's pendulum, 12 "
                        "shear elements): catches any change of the model, the DAE or the solver",
    "pendulum_6el_tip.csv": "regression reference of the 6-element variant (the paper's Fig. 4 "
                            "coarse mesh): a second mesh, so that a change of the assembly shows",
}


def scene_path(file: str):
    """Absolute scene path of a stored case (None: the embedded default scene)."""
    return None if CASES[file] is None else ROOT / CASES[file]


def sample(results) -> np.ndarray:
    """(len(TIMES), 1 + len(COLUMNS)) array: time and the stored columns at TIMES."""
    t = results["time"]
    rows = [int(np.argmin(np.abs(t - time))) for time in TIMES]
    assert np.allclose(t[rows], TIMES, atol=1e-12, rtol=0), "TIMES must be output times"
    return np.column_stack([t[rows]] + [results[c][rows] for c in COLUMNS])


def read_reference(path: Path) -> tuple[tuple[str, ...], np.ndarray]:
    """Column names and rows of a stored CSV; '#' lines are provenance comments."""
    lines = [ln for ln in path.read_text().splitlines() if ln.strip() and not ln.startswith("#")]
    names = tuple(lines[0].split(","))
    return names, np.array([[float(v) for v in ln.split(",")] for ln in lines[1:]])


@pytest.mark.parametrize("file", sorted(CASES))
def test_pendulum_matches_the_stored_reference(file):
    names, reference = read_reference(DATA / file)
    assert names == ("time",) + COLUMNS
    results = simulate(load_scene(scene_path(file), overrides=list(COMPARED_OVERRIDES)),
                       progress=False)
    got = sample(results)
    np.testing.assert_allclose(got[:, 0], reference[:, 0], rtol=0, atol=1e-12)
    for j, column in enumerate(COLUMNS, start=1):
        np.testing.assert_allclose(got[:, j], reference[:, j], rtol=0, atol=TOLERANCE[column],
                                   err_msg=f"{file}: {column}")


# --- regenerating the data ----------------------------------------------------------------------

def write_reference(file: str) -> Path:
    """Run the case of ``file`` with REFERENCE_OVERRIDES and write it with its provenance."""
    import casadi

    scene = load_scene(scene_path(file), overrides=list(REFERENCE_OVERRIDES))
    results = simulate(scene, progress=False)
    commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True,
                            text=True).stdout.strip() or "unknown"
    s = scene.solver
    header = [
        f"# scene: {CASES[file] or 'embedded default ancf_core/scene/scenes/pendulum.toml'} "
        f"({scene.beam.elements} {scene.beam.element} elements, g = {scene.gravity.g} m/s^2)",
        f"# solver: method {s.method}, rtol {s.rtol:g}, atol {s.atol:g}, max_order {s.max_order}, "
        f"dt_out {s.dt_out:g} s, compiled {results.stats.get('compiled')} (scene tolerances "
        f"overridden by {', '.join(REFERENCE_OVERRIDES)})",
        f"# date: {datetime.date.today().isoformat()}; computed with the code at git commit "
        f"{commit}; casadi {casadi.__version__}; numpy {np.__version__}",
        f"# why: {WHY[file]}",
        "# units: time s, tip_x m, tip_y m, pin_fx N, pin_fy N (force of the ground on the beam), "
        "energy_total J (T + U + V)",
        "# written by: PYTHONPATH=. python tests/regression/test_pendulum.py --write",
    ]
    rows = [",".join(f"{v:.12g}" for v in row) for row in sample(results)]
    path = DATA / file
    path.write_text("\n".join(header + [",".join(("time",) + COLUMNS)] + rows) + "\n")
    return path


if __name__ == "__main__":
    if sys.argv[1:] != ["--write"]:
        sys.exit("usage: PYTHONPATH=. python tests/regression/test_pendulum.py --write")
    for name in sorted(CASES):
        print(f"wrote {write_reference(name)}")
