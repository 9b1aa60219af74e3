"""Which modes an accuracy needs resolved, against the fastest mode BDF-5 must resolve.

The pendulum at rest, pinned, linearised (K = -dQ/de, M of eq. 7): for every mode, the largest
node displacement of its response to the release, gravity switched on at t = 0 on the straight
beam, 2 |phi' Q_g| / omega^2 times the mode's largest node amplitude (phi mass-normalised; the
linear step response). Per mesh and accuracy: the fastest mode whose release response exceeds the
accuracy (what an integrator must follow to reach it), against the mesh's fastest mode and the
element bound (casadi_models/spectrum.py), and BDF-5's unstable band 0.71 < h omega < 9.4
(ancf_core.engine.accuracy.bdf_growth). With the step counts of
``benchmarks/data/accuracy_scaling.json`` it gives the mean h omega_max of the default-accuracy
runs: BDF-5's step sits at its stability edge, not where the accuracy would put it.

    python -m benchmarks.modal_bandwidth [--elements 6 12 24 48 96] [--json F]   # ~1 min
    python -m benchmarks.modal_bandwidth --motion   # and the converged run's lines, ~3 min

The linear response leaves out what the large swing adds (centrifugal stiffening, the axial
modes it excites); it is the lower bound of what must be resolved, not the whole of it.
``--motion`` adds what the swing does excite: the spectral lines of the converged nonlinear run
(:func:`motion_lines`).
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from ancf_core.engine.accuracy import bdf_growth, fastest_frequency
from ancf_core.model.build import build_model
from casadi_models.spectrum import rest_modes

from benchmarks import provenance
from benchmarks.accuracy_calibration import DATA, pendulum_mesh

ACCURACIES = (1e-3, 1e-4, 1e-5, 1e-6, 1e-7)


def release_modes(scene) -> tuple[np.ndarray, np.ndarray]:
    """(omega rad/s, release displacement m) of every flexible mode of ``scene`` at rest: the
    largest node displacement of the mode's linear response to the scene's gravity applied at
    t = 0 (2 |phi' Q| / omega^2 times the largest node amplitude of the mass-normalised phi)."""
    model = build_model(scene)
    u = model.default_u() if model.system.u.numel() else None
    omega, phi, Q = rest_modes(model.system, model.beam.e0, u)
    omega2 = omega ** 2
    per_node = len(model.beam.e0) // (scene.beam.elements + 1)
    flexible = omega2 > 1e-6 * omega2.max()
    out_w, out_d = [], []
    for k in np.flatnonzero(flexible):
        nodes = phi[:, k].reshape(-1, per_node)[:, :2]
        amplitude = np.linalg.norm(nodes, axis=1).max()
        out_w.append(omega[k])
        out_d.append(2 * abs(phi[:, k] @ Q) / omega2[k] * amplitude)
    return np.array(out_w), np.array(out_d)


def unstable_band(order: int = 5) -> tuple[float, float]:
    """The interval of h omega (-) on which BDF-``order`` amplifies an undamped mode."""
    hw = np.linspace(1e-3, 20.0, 20001)
    bad = hw[[bdf_growth(order, 1j * x) > 1 + 1e-12 for x in hw]]
    return float(bad.min()), float(bad.max())


def motion_lines(elements: int, accuracies=ACCURACIES, dt: float = 2e-4) -> dict:
    """Per accuracy (m), the fastest spectral line (rad/s) of the converged nonlinear run of the
    default pendulum on ``elements`` elements (``accuracy_scan.REFERENCE``, outputs ``dt`` s
    apart over 1 s) whose amplitude exceeds it: the deflection of every node from the root-tip
    chord, Blackman-windowed, the largest line amplitude over the nodes. What the swing excites,
    unlike :func:`release_modes`' linear response; the window's leakage stays below 1e-7 m here
    (the lines end well below the Nyquist frequency)."""
    from ancf_core.run.check import node_positions

    from benchmarks import accuracy_scan

    scene = pendulum_mesh(elements, "solver.t_end=1.0", f"solver.dt_out={dt}")
    results, _, _, failure = accuracy_scan.Runner(scene).run(
        {**accuracy_scan.REFERENCE, "method": "index1"}, max_steps=10_000_000)
    if failure:
        raise RuntimeError(f"converged run failed: {failure}")
    P = node_positions(results, scene)
    chord = P[:, -1] - P[:, 0]
    normal = np.stack([-chord[:, 1], chord[:, 0]], axis=1) / np.linalg.norm(chord, axis=1)[:, None]
    deflection = np.einsum("tnk,tk->tn", P - P[:, :1], normal)
    window = np.blackman(len(deflection))
    lines = np.fft.rfft((deflection - deflection.mean(axis=0)) * window[:, None], axis=0)
    amplitude = 2 * np.abs(lines).max(axis=1) / window.sum()
    omega = 2 * np.pi * np.fft.rfftfreq(len(deflection), dt)
    return {f"{a:.0e}": float(omega[amplitude > a].max(initial=0.0)) for a in accuracies}


def study(elements, motion: bool = False, log=print) -> dict:
    """Per mesh: fastest mode, element bound, and per accuracy the fastest mode above it;
    ``motion``: also :func:`motion_lines` (a converged run of 1 s per mesh, ~1 min on 96)."""
    scaling_file = DATA / "accuracy_scaling.json"
    steps = {r["elements"]: r["steps"] for r in json.loads(scaling_file.read_text())["rows"]} \
        if scaling_file.exists() else {}
    band = unstable_band(5)
    rows = []
    for n in elements:
        scene = pendulum_mesh(n)
        omega, release = release_modes(scene)
        row = {"elements": n, "omega_max": float(omega.max()),
               "bound": fastest_frequency(scene.beam, scene.material), "needed": {}}
        for a in ACCURACIES:
            above = omega[release > a]
            row["needed"][f"{a:.0e}"] = {"omega": float(above.max()) if len(above) else 0.0,
                                         "modes": int(len(above))}
        if motion:
            row["motion_lines"] = motion_lines(n)
        if n in steps:  # the default-accuracy run's mean step times the fastest mode
            row["default_steps_per_s"] = steps[n]
            row["mean_h_omega_max"] = row["omega_max"] / steps[n] * scene.solver.t_end
        rows.append(row)
        log(f"{n:3d} elements: omega_max {row['omega_max']:.0f} rad/s (bound {row['bound']:.0f}), "
            + ", ".join(f"{k} m: {v['omega']:.0f} rad/s ({v['modes']} modes)"
                        for k, v in row["needed"].items())
            + (f"; default run: {steps[n]} steps, mean h omega_max {row['mean_h_omega_max']:.2f}"
               if n in steps else "")
            + (f"; converged run's lines: {row['motion_lines']}" if motion else ""))
    return {"bdf5_unstable_h_omega": band, "rows": rows}


def markdown(result: dict) -> str:
    """The study as a Markdown table."""
    accs = list(result["rows"][0]["needed"])
    lines = ["| elements | fastest mode (rad/s) | element bound (rad/s) | "
             + " | ".join(f"fastest above {a} m (modes)" for a in accs)
             + " | default run: steps (1 s), mean h omega_max |",
             "|---:|---:|---:|" + "---:|" * len(accs) + "---|"]
    for r in result["rows"]:
        cells = [f"{r['needed'][a]['omega']:.0f} ({r['needed'][a]['modes']})" for a in accs]
        run = (f"{r['default_steps_per_s']}, {r['mean_h_omega_max']:.2f}"
               if "mean_h_omega_max" in r else "-")
        lines.append(f"| {r['elements']} | {r['omega_max']:.0f} | {r['bound']:.0f} | "
                     + " | ".join(cells) + f" | {run} |")
    moving = [r for r in result["rows"] if "motion_lines" in r]
    if moving:
        accs = list(moving[0]["motion_lines"])
        lines += ["", "| elements | " + " | ".join(f"converged run: fastest line above {a} m "
                                                   "(rad/s)" for a in accs) + " |",
                  "|---:|" + "---:|" * len(accs)]
        lines += [f"| {r['elements']} | " + " | ".join(f"{r['motion_lines'][a]:.0f}" for a in accs)
                  + " |" for r in moving]
    return "\n".join(lines)


def main(argv=None) -> dict:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--elements", nargs="*", type=int, default=[6, 12, 24, 48, 96])
    p.add_argument("--motion", action="store_true",
                   help="also the spectral lines of the converged nonlinear run (~2 min more)")
    p.add_argument("--json", default=str(DATA / "modal_bandwidth.json"))
    args = p.parse_args(argv)
    prov = provenance.envelope(provenance.command("benchmarks.modal_bandwidth", argv))
    result = study(args.elements, motion=args.motion)
    band = result["bdf5_unstable_h_omega"]
    print(f"BDF-5 amplifies an undamped mode for {band[0]:.2f} < h omega < {band[1]:.2f}")
    print(markdown(result))
    provenance.write_json(args.json, result, prov)
    return result


if __name__ == "__main__":
    main()
