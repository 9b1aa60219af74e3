"""The free-falling flexible pendulum of Omar & Shabana (2001), section 6: Figs. 4-8 reproduced.

::

         y
         ^            g = 9.81 m/s^2 (Figs. 4, 5, 7) or 50 m/s^2 (Figs. 6, 8), along -y
         |
    pin  o===========================================o  tip
       root (0, 0)              L = 1.2 m                  released from rest, horizontal
                                                           b x h = 0.02 m x 0.08 m
         Fig. 8: the paper's "node 5" and "node 9", x = 0.4 and 0.8 m (or 0.5 and 0.9 m)

A beam of length 1.2 m, E = 0.7 MPa, nu = 0.3, rho = 5540 kg/m^3, pinned at its root, falls from
the horizontal under its own weight. The section is the rectangle 0.02 m x 0.08 m (A = 0.0016 m^2,
I = 8.533e-7 m^4); the paper prints I = 8.533e-6 m^4, most likely a misprint (ERRATA, "The
pendulum's data"), which is run as a variant (``pendulum_printed_inertia.toml``).

Every run uses a shipped scene of ``examples/scenes/`` (24-element meshes by overriding
``beam.elements`` of the 12-element scenes) with IDAS at rtol 1e-6, atol 1e-8 (``TOLERANCES``,
tighter than the defaults); the g = 50 m/s^2 runs write their outputs every 1 ms instead of 10 ms, because the
cross-section oscillates at about 85 Hz there (Fig. 8) and a 10 ms grid aliases it. The figures,
written into ``out_dir``:

- ``fig4_tip_6_vs_12.png``: tip position, 6 and 12 (and 24) shear elements, g = 9.81 m/s^2;
- ``fig5_energy_6el.png``: kinetic, strain, potential and total energy, 6 elements (eq. 26);
- ``fig6_configurations_g50.png``: centreline and cross-sections every 0.1 s, g = 50 m/s^2;
- ``fig7_shear_vs_cable.png``: tip position, shear vs cable element, 12 elements;
- ``fig8_ry_norm_g50.png``: ||r_y|| at the paper's nodes 5 and 9 in both readings, g = 50 m/s^2.

Run ``python examples/free_falling_pendulum.py [--out DIR] [--no-show]`` (writes and shows the
figures, prints the key numbers); the numbers are discussed in ``docs/reproduction.md``, whose
figures come from ``python examples/free_falling_pendulum.py --out docs/figures --no-show``.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib
import numpy as np

_BACKEND = matplotlib.get_backend()  # the interactive one, before ancf_core.run.plots selects Agg

from ancf_core.model.build import build_model  # noqa: E402
from ancf_core.model.outputs import ry_norm_name  # noqa: E402
from ancf_core.run.plots import centreline  # noqa: E402
from ancf_core.scene import load_scene  # noqa: E402
from ancf_core.run.simulation import simulate  # noqa: E402

import matplotlib.pyplot as plt  # noqa: E402

SCENES = Path(__file__).resolve().parent / "scenes"
SAMPLE_TIMES = (0.25, 0.5, 0.75, 1.0)  # s, where the tip positions are reported
SNAPSHOT_DT = 0.1  # s between the configurations of Fig. 6
DPI = 100  # keeps every PNG well under 150 kB

_24 = ("beam.elements=24",)
_FINE = ("solver.dt_out=0.001",)  # g = 50 excites ~85 Hz cross-section oscillations (Fig. 8)
RY_POINTS = (0.4, 0.5, 0.8, 0.9)
"""Fig. 8's "node 5" and "node 9" (m from the pin): x = 0.4 / 0.8 with the nodes counted from 1,
0.5 / 0.9 counted from 0; both readings are plotted."""
_RY = (f"outputs.ry_norm_at={list(RY_POINTS)}",)
# The numbers of docs/reproduction.md and its energy drift (Fig. 5, an integrator property) were
# measured at these, the scene defaults until the defaults became rtol 1e-5 / atol 1e-7.
TOLERANCES = ("solver.rtol=1e-6", "solver.atol=1e-8")
RUNS = {
    # name: (scene file in examples/scenes, overrides)
    "shear_6el": ("pendulum_6el.toml", ()),
    "shear_12el": ("pendulum_12el.toml", ()),
    "shear_24el": ("pendulum_12el.toml", _24 + ("scene.name=pendulum_24el",)),
    "cable_12el": ("pendulum_cable.toml", ()),
    "cable_24el": ("pendulum_cable.toml", _24 + ("scene.name=pendulum_cable_24el",)),
    "printed_inertia_12el": ("pendulum_printed_inertia.toml", ()),
    "shear_6el_g50": ("pendulum_g50_6el.toml", _FINE),
    "shear_12el_g50": ("pendulum_g50.toml", _FINE + _RY),
    "shear_24el_g50": ("pendulum_g50.toml", _FINE + _RY + _24 + ("scene.name=pendulum_g50_24el",)),
    "cable_12el_g50": ("pendulum_cable_g50.toml", _FINE),
}
"""Every run of the example."""

MESH_PAIRS = {
    # name: (coarse run, fine run)
    "6_vs_12": ("shear_6el", "shear_12el"),
    "6_vs_24": ("shear_6el", "shear_24el"),
    "12_vs_24": ("shear_12el", "shear_24el"),
    "6_vs_12_g50": ("shear_6el_g50", "shear_12el_g50"),
    "6_vs_24_g50": ("shear_6el_g50", "shear_24el_g50"),
    "12_vs_24_g50": ("shear_12el_g50", "shear_24el_g50"),
    "cable_12_vs_24": ("cable_12el", "cable_24el"),
    "shear_vs_cable": ("shear_12el", "cable_12el"),
    "shear_vs_cable_g50": ("shear_12el_g50", "cable_12el_g50"),
    "printed_vs_default": ("printed_inertia_12el", "shear_12el"),
}
"""Pairs of runs whose tip positions are compared (mesh convergence, element type, section)."""


def run(name: str):
    """Simulate one entry of :data:`RUNS`; return (results, beam model)."""
    file, overrides = RUNS[name]
    scene = load_scene(SCENES / file, overrides=[*TOLERANCES, *overrides])
    model = build_model(scene)
    return simulate(scene, model=model, progress=False), model.beam


def tip_at(results, times=SAMPLE_TIMES) -> dict[float, tuple[float, float]]:
    """Tip position (x, y) (m) at each of ``times`` (s), which must be output times."""
    t = results["time"]
    out = {}
    for time in times:
        k = int(np.argmin(np.abs(t - time)))
        if not np.isclose(t[k], time, atol=1e-9):
            raise ValueError(f"t = {time} s is not an output time of the run")
        out[time] = (float(results["tip_x"][k]), float(results["tip_y"][k]))
    return out


def tip_distance(a, b) -> np.ndarray:
    """|r_tip(a) - r_tip(b)| (m) at every output time of two runs on the same output grid."""
    return np.hypot(a["tip_x"] - b["tip_x"], a["tip_y"] - b["tip_y"])


def energy_drift(results) -> float:
    """max_t |E(t) - E(0)| (J) of the total energy E = T + U + V (eq. 26)."""
    E = results["energy_total"]
    return float(np.max(np.abs(E - E[0])))


def dominant_frequency(signal: np.ndarray, dt: float, above: float = 40.0) -> float:
    """Frequency (Hz) of the largest spectral peak of ``signal`` (sampled every ``dt`` s) above
    ``above`` Hz (Hann window): the cross-section oscillation of Fig. 8, not the swing."""
    y = (signal - signal.mean()) * np.hanning(len(signal))
    f = np.fft.rfftfreq(len(y), dt)
    amplitude = np.abs(np.fft.rfft(y))
    band = f > above
    return float(f[band][np.argmax(amplitude[band])])


def thickness_mode(scene) -> float:
    """Frequency (Hz) of the uniform stretch of the cross-section, sqrt(12 (lambda + 2 mu) /
    (rho h^2)) / (2 pi): the stiffness (lambda + 2 mu) b h l of E22 against the inertia
    J2 = rho b l h^3 / 12 of r_y (eqs. 7, 13), at rest."""
    m = scene.material
    lam_2mu = m.E * (1 - m.nu) / ((1 + m.nu) * (1 - 2 * m.nu))
    return float(np.sqrt(12 * lam_2mu / (m.rho * scene.beam.height ** 2)) / (2 * np.pi))


def key_numbers(res: dict) -> dict:
    """The numbers ``docs/reproduction.md`` reports, from the results of every run."""
    numbers = {
        "tip": {name: tip_at(r) for name, r in res.items()},
        "energy_drift": {name: energy_drift(r) for name, r in res.items()},
        "kinetic_energy_max": {name: float(r["energy_kinetic"].max()) for name, r in res.items()},
        "cpu_time": {name: float(r.stats["cpu_time"]) for name, r in res.items()},
        "nsteps": {name: int(r.stats["nsteps"]) for name, r in res.items()},
        "tip_radius_max": {name: float(np.hypot(r["tip_x"], r["tip_y"]).max())
                           for name, r in res.items()},
        "tip_difference_t1": {}, "tip_difference_max": {},
    }
    for pair, (a, b) in MESH_PAIRS.items():
        d = tip_distance(res[a], res[b])
        numbers["tip_difference_t1"][pair] = float(d[-1])
        numbers["tip_difference_max"][pair] = float(d.max())
    r = res["shear_12el_g50"]
    columns = {x: r[ry_norm_name(x)] for x in RY_POINTS}
    numbers["ry_norm_g50"] = {x: (float(c.min()), float(c.max())) for x, c in columns.items()}
    dt = float(r["time"][1] - r["time"][0])
    numbers["ry_norm_g50_peak_hz"] = {x: dominant_frequency(c, dt) for x, c in columns.items()}
    numbers["thickness_mode_hz"] = thickness_mode(r.scene)
    return numbers


# --- figures ------------------------------------------------------------------------------------

def fig4_tip(res, path):
    """Fig. 4: tip position with 6 and 12 shear elements (24 for reference), g = 9.81 m/s^2."""
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for name, style, label in (("shear_6el", "--", "6 elements"),
                               ("shear_12el", "-", "12 elements"),
                               ("shear_24el", ":", "24 elements")):
        r = res[name]
        ax.plot(r["time"], r["tip_x"], style, color="C0", label=f"x, {label}")
        ax.plot(r["time"], r["tip_y"], style, color="C3", label=f"y, {label}")
    ax.set(xlabel="time (s)", ylabel="tip position (m)",
           title="Fig. 4: tip of the falling pendulum, g = 9.81 m/s$^2$")
    ax.grid(True)
    ax.legend(fontsize=7, ncol=2)
    return _save(fig, path)


def fig5_energy(r, path):
    """Fig. 5: energy balance of the 6-element model (eq. 26) and the drift of the total."""
    fig, (ax, ax_d) = plt.subplots(2, 1, figsize=(6.4, 5.6), sharex=True,
                                   gridspec_kw={"height_ratios": [3, 1.3]})
    for name, style, label in (("energy_kinetic", "-", "kinetic T"),
                               ("energy_potential", "-.", "potential V"),
                               ("energy_strain", "--", "strain U"),
                               ("energy_total", "-", "total T + U + V")):
        ax.plot(r["time"], r[name], style, label=label, lw=2.0 if name == "energy_total" else 1.2)
    ax.set(ylabel="energy (J)", title="Fig. 5: energy balance, 6 elements, g = 9.81 m/s$^2$")
    ax.grid(True)
    ax.legend(fontsize=8)
    E = r["energy_total"]
    ax_d.plot(r["time"], E - E[0], color="k")
    ax_d.set(xlabel="time (s)", ylabel="E(t) - E(0) (J)")
    ax_d.ticklabel_format(axis="y", style="sci", scilimits=(0, 0))
    ax_d.grid(True)
    return _save(fig, path)


def fig6_configurations(r, beam, path):
    """Fig. 6: centreline and nodal cross-sections every SNAPSHOT_DT, 12 elements, g = 50."""
    fig, ax = plt.subplots(figsize=(7.2, 5.0))
    h = beam.section.h
    t = r["time"]
    picks = [int(np.argmin(np.abs(t - s))) for s in np.arange(0.0, t[-1] + 1e-9, SNAPSHOT_DT)]
    colours = plt.cm.viridis(np.linspace(0.0, 0.9, len(picks)))
    for k, colour in zip(picks, colours):
        pts = centreline(beam, r.e[k])
        ax.plot(pts[:, 0], pts[:, 1], color=colour, lw=1.3, label=f"t = {t[k]:.1f} s")
        for node in range(beam.mesh.n_nodes):  # the cross-section r +- h/2 r_y (eq. 2)
            q = r.e[k][beam.mesh.node_dofs(node)]
            ends = np.array([q[:2] - 0.5 * h * q[4:6], q[:2] + 0.5 * h * q[4:6]])
            ax.plot(ends[:, 0], ends[:, 1], color=colour, lw=0.8)
    ax.plot([0.0], [0.0], "ko", ms=4)
    ax.set(xlabel="x (m)", ylabel="y (m)",
           title="Fig. 6: configurations, 12 elements, g = 50 m/s$^2$")
    ax.set_aspect("equal")
    ax.grid(True)
    ax.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.01, 0.5))
    return _save(fig, path)


def fig7_shear_vs_cable(res, path):
    """Fig. 7: tip position, shear-deformable vs cable (Euler-Bernoulli) element, 12 elements."""
    fig, axes = plt.subplots(1, 2, figsize=(9.6, 4.0), sharey=True)
    for ax, suffix, g in zip(axes, ("", "_g50"), ("9.81", "50")):
        for name, style, label in ((f"shear_12el{suffix}", "-", "shear"),
                                   (f"cable_12el{suffix}", "--", "cable")):
            r = res[name]
            ax.plot(r["time"], r["tip_x"], style, color="C0", label=f"x, {label}")
            ax.plot(r["time"], r["tip_y"], style, color="C3", label=f"y, {label}")
        ax.set(xlabel="time (s)", title=f"g = {g} m/s$^2$")
        ax.grid(True)
        ax.legend(fontsize=7)
    axes[0].set_ylabel("tip position (m)")
    fig.suptitle("Fig. 7: shear-deformable vs cable element, 12 elements", fontsize=11)
    return _save(fig, path)


def fig8_ry(res, path):
    """Fig. 8: ||r_y|| at the paper's nodes 5 and 9 in both readings (x = 0.4, 0.8 m counted
    from 1; 0.5, 0.9 m from 0), 12 elements and 24 elements at the same points, g = 50."""
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.2), sharey=True)
    r12, r24 = res["shear_12el_g50"], res["shear_24el_g50"]
    readings = (("nodes counted from 1", (0.4, 0.8)), ("nodes counted from 0", (0.5, 0.9)))
    for ax, (reading, points) in zip(axes, readings):
        for colour, node, x in zip(("C0", "C1"), (5, 9), points):
            ax.plot(r12["time"], r12[ry_norm_name(x)], "-", color=colour,
                    label=f"node {node}: x = {x} m, 12 elements")
            ax.plot(r24["time"], r24[ry_norm_name(x)], ":", color=colour,
                    label="same point, 24 elements")
        ax.set(xlabel="time (s)", title=reading)
        ax.grid(True)
        ax.legend(fontsize=7)
    axes[0].set_ylabel("||r_y|| (-)")
    fig.suptitle("Fig. 8: cross-section stretch, g = 50 m/s$^2$", fontsize=11)
    return _save(fig, path)


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    return path


# --- the example --------------------------------------------------------------------------------

def main(show_plot: bool = False, out_dir=None) -> dict:
    """Run every scene of :data:`RUNS`, write the figures, return the key numbers.

    Parameters
    ----------
    show_plot : bool
        Show the figures on screen (``plt.show``) after writing them.
    out_dir : path-like, optional
        Folder for the PNGs (created); default ``out/pendulum`` in the working directory.

    Returns
    -------
    dict
        ``tip[run][t] = (x, y)`` (m) at t in :data:`SAMPLE_TIMES`; ``energy_drift[run]`` (J),
        ``kinetic_energy_max[run]`` (J), ``cpu_time[run]`` (s), ``nsteps[run]``,
        ``tip_radius_max[run]`` (m, the largest distance of the tip from the pin: L = 1.2 m
        unstretched);
        ``tip_difference_t1[pair]`` and ``tip_difference_max[pair]`` (m), the tip distance at
        t = 1 s and its maximum over the run for the pairs of :data:`MESH_PAIRS`;
        ``ry_norm_g50[node] = (min, max)`` and ``ry_norm_g50_peak_hz[node]`` (its dominant
        frequency above 40 Hz), ``thickness_mode_hz`` (:func:`thickness_mode`); ``figures``,
        the PNG paths.
    """
    if show_plot:
        plt.switch_backend(_BACKEND)
    out = Path("out/pendulum" if out_dir is None else out_dir)
    out.mkdir(parents=True, exist_ok=True)
    res, beams = {}, {}
    for name in RUNS:
        res[name], beams[name] = run(name)
    figures = [
        fig4_tip(res, out / "fig4_tip_6_vs_12.png"),
        fig5_energy(res["shear_6el"], out / "fig5_energy_6el.png"),
        fig6_configurations(res["shear_12el_g50"], beams["shear_12el_g50"],
                            out / "fig6_configurations_g50.png"),
        fig7_shear_vs_cable(res, out / "fig7_shear_vs_cable.png"),
        fig8_ry(res, out / "fig8_ry_norm_g50.png"),
    ]
    if show_plot:
        plt.show()
    plt.close("all")
    numbers = key_numbers(res)
    numbers["figures"] = figures
    return numbers


def summary(numbers: dict) -> str:
    """The key numbers as text: tip positions, differences, energy drift, CPU times."""
    times = "  ".join(f"t = {t:4.2f} s (x, y) m  " for t in SAMPLE_TIMES)
    lines = [f"{'run':24s} {times}  drift (J)  max T (J)  CPU (s)  steps"]
    for name, tips in numbers["tip"].items():
        cells = "  ".join(f"({x:+.5f}, {y:+.5f})" for x, y in tips.values())
        lines.append(f"{name:24s} {cells}  {numbers['energy_drift'][name]:.2e}  "
                     f"{numbers['kinetic_energy_max'][name]:9.2f}  "
                     f"{numbers['cpu_time'][name]:6.2f}  {numbers['nsteps'][name]:6d}")
    lines.append("largest tip distance from the pin (m): " + ", ".join(
        f"{name} {d:.4f}" for name, d in numbers["tip_radius_max"].items()))
    lines.append("tip distance (m)         at t = 1 s    max over 0..1 s")
    for pair, d in numbers["tip_difference_t1"].items():
        lines.append(f"{pair:24s} {d:.3e}     {numbers['tip_difference_max'][pair]:.3e}")
    for x, (lo, hi) in numbers["ry_norm_g50"].items():
        lines.append(f"||r_y|| at x = {x} m, g = 50: {lo:.5f} .. {hi:.5f}, oscillating at "
                     f"{numbers['ry_norm_g50_peak_hz'][x]:.1f} Hz")
    lines.append(f"cross-section stretch mode at rest: {numbers['thickness_mode_hz']:.1f} Hz")
    return "\n".join(lines)


if __name__ == "__main__":
    import argparse

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=None, help="folder for the PNGs (default: out/pendulum)")
    parser.add_argument("--no-show", action="store_true", help="write the PNGs only")
    args = parser.parse_args()
    print(summary(main(show_plot=not args.no_show, out_dir=args.out)))
