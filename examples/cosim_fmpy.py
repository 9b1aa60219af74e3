"""A co-simulation master in Python: fmpy drives the beam FMU and a PD controller stops its swing.

::

         y
         ^                                  g = 9.81 m/s^2
         |
    pin  o===========================================o  tip     released from rest, horizontal
      ^  root (0, 0)            L = 1.2 m                        6 cable elements
      |
      root_torque = -k (phi - phi_target) - c phi_dot,    phi = atan2(tip_y, tip_x)

The beam is the shipped scene ``examples/scenes/pendulum_root_torque.toml``: the pendulum of
Omar & Shabana (2001) with 6 cable elements, E = 1e8 Pa and Kelvin-Voigt damping 1e-2 s, built as
an FMU with one input, the counter-clockwise moment on its root (``[fmu] inputs``). The master
loop (:mod:`fmu.master`) is the whole co-simulation: at every communication point it reads the
tip from the FMU, evaluates the PD law of the chord angle phi (zero-order hold over the step)
and sets the torque before the next ``fmi2DoStep``. It runs twice, with the controller and
without it (k = c = 0), for 3 s.

A torque at the root fed back from the tip is non-collocated control of a flexible arm: the tip
first moves against the root's rotation (a +1 N m torque on the weightless beam at rest moves
the tip down by 0.3 mm in the first 0.1 s). At E = 0.7e6 Pa (shear) the swing grew without bound
for every damping gain tried (c = 5 to 15 N m s/rad), at 1e7 Pa (cable) it was not damped
(c = 5) or grew (c = 10); at 1e8 Pa the lowest bending mode (~33 rad/s) lies far above the swing
(~3.5 rad/s) and the loop is stable for c up to ~10 N m s/rad (c = 20 was not).

Run ``python examples/cosim_fmpy.py [--out DIR] [--show]``: writes ``cosim_fmpy.png`` (tip speed
and root torque against time) and prints the final tip speeds.
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import matplotlib
import numpy as np

_BACKEND = matplotlib.get_backend()  # the interactive one, before switching to Agg
matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402

from fmu.build import build_fmu  # noqa: E402
from fmu.master import Unpacked  # noqa: E402

SCENE = Path(__file__).resolve().parent / "scenes" / "pendulum_root_torque.toml"
GAINS = {"k": 10.0, "c": 10.0}  # N m/rad, N m s/rad
PHI_TARGET = -math.pi / 2  # rad: hanging straight down
DT = 0.01  # s, communication step
T_END = 3.0  # s, about 1.7 periods of the swing
LAST = 0.5  # s: the final window in which the remaining swing is measured
TIP = ("tip_x", "tip_y", "tip_vx", "tip_vy")
DPI = 100


def pd_torque(x: float, y: float, vx: float, vy: float, k: float, c: float) -> float:
    """Root torque (N m, counter-clockwise) of the PD law on the chord angle (module docstring)."""
    phi = math.atan2(y, x)
    phi_dot = (x * vy - y * vx) / (x * x + y * y)
    return -k * (phi - PHI_TARGET) - c * phi_dot


def cosimulate(fmu_path: Path, k: float, c: float) -> dict[str, np.ndarray]:
    """The master loop (:mod:`fmu.master`): one FMU instance, the PD law in Python before every
    step of :data:`DT`.

    Returns the tip outputs, the applied torque (held over the step that starts at each time)
    and ``time`` (s), one entry per communication point.
    """
    fmu = Unpacked(fmu_path)
    try:
        beam = fmu.instance("beam", logging=False)
        beam.initialize()
        out = beam.run(T_END, DT, controller=lambda t, y: {
            "root_torque": pd_torque(*(y[n] for n in TIP), k, c)})
        beam.free()
    finally:
        fmu.close()
    runs = {n: out[n] for n in ("time", *TIP)}
    runs["root_torque"] = np.array([pd_torque(*tip, k, c) for tip in zip(*(out[n] for n in TIP))])
    return runs


def plot(runs: dict, path: Path) -> Path:
    """Tip speed and root torque of both runs against time."""
    fig, (ax_v, ax_m) = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True)
    labels = {"controlled": f"PD, k = {GAINS['k']:g} N m/rad, c = {GAINS['c']:g} N m s/rad",
              "uncontrolled": "no torque"}
    for name, r in runs.items():
        ax_v.plot(r["time"], np.hypot(r["tip_vx"], r["tip_vy"]), label=labels.get(name, name))
        ax_m.plot(r["time"], r["root_torque"], label=labels.get(name, name))
    ax_v.set_ylabel("tip speed (m/s)")
    ax_m.set_ylabel("root torque (N m)")
    ax_m.set_xlabel("t (s)")
    ax_v.legend()
    ax_v.set_title(f"beam FMU with a PD controller on its root, fmpy master, step {DT:g} s")
    for ax in (ax_v, ax_m):
        ax.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    return path


def main(show_plot: bool = False, out_dir=None) -> dict:
    """Build the FMU, co-simulate with and without the controller, plot; return key numbers.

    Parameters
    ----------
    show_plot : bool
        Show the figure on screen after writing it.
    out_dir : path-like, optional
        Folder for the FMU and the PNG (created); default ``out/cosim_fmpy``.

    Returns
    -------
    dict
        ``final_tip_speed[run]`` and ``peak_tip_speed_last[run]`` (m/s, the largest tip speed
        in the last :data:`LAST` s) for the runs ``"controlled"`` and ``"uncontrolled"``;
        ``peak_torque`` (N m); ``wall_time[run]`` (s); ``figure``, the PNG path; ``fmu``.
    """
    if show_plot:
        plt.switch_backend(_BACKEND)
    out = Path("out/cosim_fmpy" if out_dir is None else out_dir)
    out.mkdir(parents=True, exist_ok=True)
    fmu_path = build_fmu(SCENE, out / "pendulum_root_torque.fmu")
    runs, wall = {}, {}
    for name, gains in (("controlled", GAINS), ("uncontrolled", {"k": 0.0, "c": 0.0})):
        start = time.perf_counter()
        runs[name] = cosimulate(fmu_path, **gains)
        wall[name] = time.perf_counter() - start
    figure = plot(runs, out / "cosim_fmpy.png")
    if show_plot:
        plt.show()
    plt.close("all")
    last = {n: r["time"] >= T_END - LAST - 1e-9 for n, r in runs.items()}
    speed = {n: np.hypot(r["tip_vx"], r["tip_vy"]) for n, r in runs.items()}
    return {
        "final_tip_speed": {n: float(s[-1]) for n, s in speed.items()},
        "peak_tip_speed_last": {n: float(s[last[n]].max()) for n, s in speed.items()},
        "peak_torque": float(np.max(np.abs(runs["controlled"]["root_torque"]))),
        "wall_time": wall,
        "figure": figure,
        "fmu": fmu_path,
    }


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=None, help="output folder (default out/cosim_fmpy)")
    parser.add_argument("--show", action="store_true", help="show the figure")
    args = parser.parse_args()
    numbers = main(show_plot=args.show, out_dir=args.out)
    for key in ("final_tip_speed", "peak_tip_speed_last"):
        print(key, {n: round(v, 4) for n, v in numbers[key].items()}, "m/s")
    print("peak torque", round(numbers["peak_torque"], 2), "N m; figure", numbers["figure"])
