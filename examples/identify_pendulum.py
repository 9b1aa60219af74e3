"""Young's modulus and damping of the default pendulum recovered from a noisy tip trajectory.

::

         y
         ^            g = 9.81 m/s^2, along -y
         |
    pin  o===========================================o  tip: x, y measured every 10 ms
       root (0, 0)              L = 1.2 m                  with 1 mm Gaussian noise

The "measurement" is the project's own run of the default pendulum (12 shear elements, 1 s) at
a known E = 0.77 MPa and Kelvin-Voigt damping 0.02 s (the scene has E = 0.7 MPa and no
damping), its tip position with 1 mm of seeded Gaussian noise added. :func:`ancf_core.studies.identify.
identify` fits E and the damping from the scene's values (E = 0.7 MPa, damping 0) by least
squares on the exact (IDAS forward) sensitivities and reports 95 % confidence intervals.

The damped runs use ``solver.atol_v = 1e-5`` m/s (100 atol): the damping makes the
cross-section modes stiff, and holding their velocities to atol = 1e-7 is a failure cycle
(docs/performance.md, "Velocity tolerance on damped steel").

Run ``python examples/identify_pendulum.py [--out DIR] [--set KEY=VALUE ...]`` (102 s wall
on two shared cores, measured; ``--out`` writes the estimates and the fitted trajectory).
``--measurement FILE`` writes the synthetic measurement only: ``examples/data/pendulum_tip_4el.csv``
(4 elements, 0.3 s), which the README's ``ancf identify`` line fits, was made so.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from ancf_core.studies.identify import identify, write_identification
from ancf_core.run.results import structured
from ancf_core.scene import load_scene
from ancf_core.run.simulation import simulate

TRUE = {"material.E": 0.77e6, "material.damping": 0.02}  # Pa, s
NOISE = 1e-3  # m, standard deviation of the measured tip coordinates
SEED = 19
SOLVER = ("solver.atol_v=1e-5",)  # m/s, see the module's docstring
COLUMNS = ("tip_x", "tip_y")


def synthetic_measurement(overrides=(), noise: float = NOISE, seed: int = SEED) -> np.ndarray:
    """The tip trajectory of the default pendulum at :data:`TRUE` (after t = 0) with Gaussian
    noise (m) from numpy's generator seeded with ``seed``: a structured array time, tip_x, tip_y."""
    truth = load_scene(None, overrides=[*SOLVER, *overrides,
                                        *(f"{k}={v!r}" for k, v in TRUE.items())])
    run = simulate(truth, progress=False)
    rng = np.random.default_rng(seed)
    t = run["time"][1:]
    return structured(["time", *COLUMNS],
                      [t, *(run[c][1:] + rng.normal(0.0, noise, t.size) for c in COLUMNS)])


def main(show_plot: bool = False, overrides=(), out_dir=None) -> dict:
    """Make the measurement, fit E and the damping from the scene's values; return the
    estimates, intervals, their errors relative to the truth and the fit's convergence.
    ``overrides`` (``--set`` style) shrink the case for tests."""
    data = synthetic_measurement(overrides)
    scene = load_scene(None, overrides=[*SOLVER, *overrides])
    result = identify(scene, data, fit=list(TRUE))
    if out_dir is not None:
        write_identification(result, out_dir, "synthetic (examples/identify_pendulum.py)")
    errors = {k: result.estimates[k] / v - 1.0 for k, v in TRUE.items()}
    for k, v in TRUE.items():
        lo, hi = result.intervals[k]
        print(f"{k}: true {v:.6g}, start {result.start[k]:.6g}, estimate "
              f"{result.estimates[k]:.6g} ({100 * errors[k]:+.2f} %), 95 % interval "
              f"[{lo:.6g}, {hi:.6g}], standard error {result.standard_errors[k]:.3g}")
    print(f"{result.iterations} runs, {result.jacobians} sensitivity runs, converged: "
          f"{result.converged}; rms residual " +
          ", ".join(f"{c} {1e3 * v:.3f} mm" for c, v in result.rms.items()))
    if show_plot:
        _plot(result)
    return {"estimates": result.estimates, "intervals": result.intervals,
            "relative_errors": errors, "converged": result.converged, "result": result}


def _plot(result) -> None:
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots()
    for c in result.columns:
        ax.plot(result.data["time"], result.data[c], ".", ms=3, label=f"{c} measured")
        ax.plot(result.fitted["time"], result.fitted[c], label=f"{c} fitted")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("m")
    ax.legend()
    plt.show()


def write_measurement(path, overrides=()) -> None:
    """Write :func:`synthetic_measurement` as a CSV ``ancf identify --data`` reads, its making
    in ``#`` lines."""
    data = synthetic_measurement(overrides)
    sets = "".join(f" --set {o}" for o in overrides)
    with open(path, "w") as f:
        f.write(f"# synthetic tip of the default pendulum{sets and ' with' + sets} at "
                f"{', '.join(f'{k} = {v:g}' for k, v in TRUE.items())}, {NOISE * 1e3:g} mm "
                f"noise (seed {SEED})\n# made by: python examples/identify_pendulum.py{sets} "
                f"--measurement {path}\n")
        f.write(",".join(data.dtype.names) + "\n")
        np.savetxt(f, np.column_stack([data[n] for n in data.dtype.names]), delimiter=",",
                   fmt="%.12g")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=None, help="write identification.json, fitted.csv, ...")
    parser.add_argument("--show", action="store_true", help="plot the fit")
    parser.add_argument("--set", dest="overrides", action="append", default=[],
                        metavar="KEY=VALUE", help="a scene override (a smaller case)")
    parser.add_argument("--measurement", default=None, metavar="CSV",
                        help="only write the synthetic measurement to CSV")
    args = parser.parse_args()
    if args.measurement:
        write_measurement(args.measurement, args.overrides)
    else:
        if args.out:
            from ancf_core.run.outfolder import prepare

            prepare(args.out)
        start = time.perf_counter()
        main(show_plot=args.show, overrides=args.overrides, out_dir=args.out)
        print(f"wall time {time.perf_counter() - start:.0f} s")
