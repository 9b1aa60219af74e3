"""Rest-to-rest slewing of a flexible arm by optimal control: a thin script on
:func:`ancf_core.control.rest_to_rest.rest_to_rest`.

::

          y
          ^    o  tip: at rest at (0, L) after time T, stress free
          |    |
          |    |            tau(t): torque on the root cross-section (counter-clockwise)
     tau  |    |
      ->  o=============================o  tip: at rest along +x at t = 0
    pin (0, 0)             L = 1 m         aluminium 5 mm (in plane) x 20 mm, g = 0

Problem: turn the arm of ``examples/scenes/flexible_arm_cable.toml`` (or ``flexible_arm.toml``,
shear element) by 90 degrees in the fixed time T from rest to rest, minimising int_0^T tau^2 dt.
The library call holds every recipe (transcription, scaling, coordinates, terminal conditions,
initial guess, IPOPT options; ``docs/optimal_control.md``) and re-simulates both the optimal
torque and the rigid-body optimum with the project's own integrator. This script adds the
figure ``ocp_flexible_arm.png`` (in ``out_dir``): both torques and both tip deviations from the
target after T.

Run ``python examples/ocp_flexible_arm.py [--element cable|shear] [--elements 2] [--N 40]
[--T 0.22] [--out DIR] [--no-show]``.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib
import numpy as np

_BACKEND = matplotlib.get_backend()  # the interactive one, before ancf_core.run.plots selects Agg

from ancf_core.ocp import elastic_modes, ocp_model, pin_inertia  # noqa: E402
from ancf_core.rest_to_rest import rest_to_rest, tip_deviation  # noqa: E402
from ancf_core.scene import load_scene  # noqa: E402

import matplotlib.pyplot as plt  # noqa: E402

SCENES = Path(__file__).resolve().parent / "scenes"
THETA_F = np.pi / 2  # rad, the slewing angle
BETA_L1 = 3.926602312  # first root of tan(x) = tanh(x): pinned-free beam, first elastic mode


def arm_scene(element: str = "cable", elements: int = 2):
    """The flexible-arm scene with ``elements`` elements of type ``element``."""
    name = "flexible_arm_cable.toml" if element == "cable" else "flexible_arm.toml"
    return load_scene(SCENES / name, overrides=[f"beam.elements={elements}",
                                                 f"beam.element={element}"])


def first_bending_frequency(scene) -> float:
    """omega_1 (rad/s) of the pinned-free Euler-Bernoulli beam: (beta L)^2 sqrt(E I / (rho A L^4))."""
    b, m = scene.beam, scene.material
    I, A = b.width * b.height**3 / 12.0, b.width * b.height
    return BETA_L1**2 * np.sqrt(m.E * I / (m.rho * A * b.length**4))


def plot(runs: dict, T: float, L: float, path: Path) -> Path:
    """Torques (top) and tip deviation from the turned rest position (bottom), both torques."""
    fig, (ax_u, ax_d) = plt.subplots(2, 1, figsize=(7.0, 6.0))
    for (label, run), colour in zip(runs.items(), ("C0", "C3")):
        t = run["time"]
        n = len(run["torque"]) - 1
        ax_u.step(np.arange(n + 1) * T / n, run["torque"], where="post", color=colour, label=label)
        after = t >= T - 1e-12
        ax_d.semilogy(t[after], np.maximum(tip_deviation(run, (0.0, L))[after], 1e-7), color=colour,
                      lw=0.8, label=label)
    ax_u.set(xlabel="time (s)", ylabel="root torque (N m)", xlim=(0.0, 1.05 * T),
             title=f"90 degree rest-to-rest turn in T = {T:g} s")
    ax_d.set(xlabel="time (s)", ylabel="|tip - (0, L)| after T (m)")
    for ax in (ax_u, ax_d):
        ax.axvline(T, color="k", lw=0.6, ls=":")
        ax.grid(True, which="both", lw=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def main(show_plot: bool = False, out_dir=None, elements: int = 2, element: str = "cable",
         N: int = 40, T: float = 0.22, degree: int | None = None) -> dict:
    """Solve the task, plot both torques' motion, return the numbers.

    Returns
    -------
    dict
        ``result`` (:class:`ancf_core.control.rest_to_rest.RestToRest`), ``omega_1`` (rad/s: ``analytic``
        beam theory, ``model`` the linearised model), ``period_1`` (s), ``T`` (s), ``N``,
        ``I_pin`` (kg m^2), ``residual_ratio`` (rigid / optimal residual vibration),
        ``angle_error`` (rad: the tip's polar angle at T minus 90 degrees, optimal torque) and
        ``figure`` (the PNG path).
    """
    if show_plot:
        plt.switch_backend(_BACKEND)
    out = Path("out/ocp_flexible_arm" if out_dir is None else out_dir)
    out.mkdir(parents=True, exist_ok=True)
    scene = arm_scene(element, elements)
    result = rest_to_rest(scene, THETA_F, T, intervals=N, degree=degree)
    ocp = ocp_model(scene, controls=["root_torque"])
    I_pin = pin_inertia(ocp)
    runs = {"optimal (flexible model)": result.runs["optimal"],
            "rigid-body optimal": result.runs["rigid"]}
    L = scene.beam.length
    at_T = result.runs["optimal"]
    k = int(np.argmin(np.abs(at_T["time"] - T)))
    numbers = {"result": result, "T": T, "N": N, "I_pin": I_pin,
               "omega_1": {"analytic": first_bending_frequency(scene),
                           "model": float(elastic_modes(ocp, ocp.x_rest)[0][1])},
               "residual_ratio": result.rigid_residual_vibration / result.residual_vibration,
               "angle_error": float(np.arctan2(at_T["tip_y"][k], at_T["tip_x"][k])) - THETA_F}
    numbers["period_1"] = 2 * np.pi / numbers["omega_1"]["analytic"]
    numbers["figure"] = plot(runs, T, L, out / "ocp_flexible_arm.png")
    if show_plot:
        plt.show()
    return numbers


def summary(n: dict) -> str:
    """The key numbers as text."""
    r = n["result"]
    return "\n".join([
        f"first bending mode: {n['omega_1']['analytic']:.1f} rad/s (beam theory), "
        f"{n['omega_1']['model']:.1f} rad/s (model); period {n['period_1'] * 1e3:.1f} ms; "
        f"T = {n['T']:g} s = {n['T'] / n['period_1']:.2f} periods, N = {n['N']}",
        f"I_pin = {n['I_pin']:.6g} kg m^2; modes held at rest: "
        + ", ".join(f"{w:.1f}" for w in r.held_modes) + " rad/s",
        f"IPOPT: {r.status}, {r.iterations} iterations; int tau^2 = {r.objective:.4f} x rigid "
        f"optimum; {r.wall_time:.1f} s in all",
        f"tip angle error at T {n['angle_error']:+.2e} rad; max tip deviation after T: optimal "
        f"{r.residual_vibration:.3e} m, rigid-optimal {r.rigid_residual_vibration:.3e} m "
        f"(ratio {n['residual_ratio']:.1f})"])


if __name__ == "__main__":
    import argparse

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--element", default="cable",
                        choices=("cable", "shear", "shear_locking_free"))
    parser.add_argument("--elements", type=int, default=2)
    parser.add_argument("--N", type=int, default=40, help="collocation intervals")
    parser.add_argument("--T", type=float, default=0.22, help="manoeuvre time (s)")
    parser.add_argument("--out", default=None, help="folder for the PNG")
    parser.add_argument("--no-show", action="store_true", help="write the PNG only")
    args = parser.parse_args()
    print(summary(main(show_plot=not args.no_show, out_dir=args.out, elements=args.elements,
                       element=args.element, N=args.N, T=args.T)))
