"""PNG plots of a run: tip position, energy balance, configuration snapshots, ||r_y||."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from casadi_models import BeamModel


def centreline(beam: BeamModel, e: np.ndarray, per_element: int = 8) -> np.ndarray:
    """(k, 2) points (m) of the centreline r(x, 0) of configuration ``e``."""
    mesh = beam.mesh
    l = mesh.element_length
    S_fun = mesh.element.shape_functions(l)
    xs = np.linspace(0.0, l, per_element + 1)
    S = [np.array(S_fun(x, 0.0)[0]) for x in xs]
    pts = [np.asarray(e)[mesh.element_dofs()[0]] @ S[0].T]
    for dofs in mesh.element_dofs():
        pts.extend(S_i @ np.asarray(e)[dofs] for S_i in S[1:])
    return np.array(pts)


def plot_all(results, beam: BeamModel, out_dir) -> list[Path]:
    """Write every plot the results support into ``out_dir``; return the paths written."""
    out = Path(out_dir)
    paths = [_tip(results, out / "tip_position.png"), _energy(results, out / "energy.png"),
             _snapshots(results, beam, out / "configurations.png")]
    ry = [n for n in results.names if n.startswith("ry_norm_")]
    if ry:
        paths.append(_ry(results, ry, out / "ry_norm.png"))
    return paths


def _tip(r, path):
    fig, ax = _figure((6, 4))
    ax.plot(r["time"], r["tip_x"], label="tip x")
    ax.plot(r["time"], r["tip_y"], label="tip y")
    ax.set(xlabel="time (s)", ylabel="position (m)", title="Tip position")
    ax.grid(True)
    ax.legend()
    return _save(fig, path)


def _energy(r, path):
    fig, ax = _figure((6, 4))
    for name, label in (("energy_kinetic", "kinetic T"), ("energy_strain", "strain U"),
                        ("energy_potential", "potential V"), ("energy_total", "total T+U+V")):
        ax.plot(r["time"], r[name], label=label)
    ax.set(xlabel="time (s)", ylabel="energy (J)", title="Energy balance")
    ax.grid(True)
    ax.legend()
    return _save(fig, path)


def _snapshots(r, beam, path, count: int = 11):
    fig, ax = _figure((6, 5))
    idx = np.unique(np.linspace(0, len(r["time"]) - 1, count).round().astype(int))
    for k in idx:
        pts = centreline(beam, r.e[k])
        ax.plot(pts[:, 0], pts[:, 1], lw=1.2, label=f"t = {r['time'][k]:.2f} s")
    ax.set(xlabel="x (m)", ylabel="y (m)", title="Configurations")
    ax.set_aspect("equal")
    ax.grid(True)
    ax.legend(fontsize=6, loc="best")
    return _save(fig, path)


def _ry(r, names, path):
    fig, ax = _figure((6, 4))
    for name in names:
        ax.plot(r["time"], r[name], label=f"node {name.rsplit('_', 1)[1]}")
    ax.set(xlabel="time (s)", ylabel="||r_y|| (-)", title="Cross-section stretch")
    ax.grid(True)
    ax.legend()
    return _save(fig, path)


def _figure(size):
    # a bare Figure renders to files without pyplot, so no backend or global state is touched
    fig = Figure(figsize=size)
    return fig, fig.subplots()


def _save(fig, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    return path
