"""What ``ancf run`` and ``ancf info`` print about a scene's model before it runs: elements,
coordinates, mass, joints, the solver settings and the fastest mode, the outputs.
"""

from __future__ import annotations

import numpy as np

from ancf_core.engine.accuracy import chosen_settings, fastest_frequency
from ancf_core.engine.options import SolverOptions


def model_summary(model) -> str:
    """A few lines describing the model of a scene: elements, coordinates, mass, joints, outputs."""
    b, m = model.beam, model.scene.material  # the beam is per unit E: E is a parameter
    mesh = b.mesh
    p = mesh.element.coords_per_node
    # the x-x block of M sums to the mass; summed over its sparse entries (a dense M is
    # 288 MB at 1000 elements)
    rows, cols = (np.array(i) for i in b.M.sparsity().get_triplet())
    mass = np.array(b.M.nonzeros())[(rows % p == 0) & (cols % p == 0)].sum()
    joints = ", ".join(f"{j.kind}@{j.node}" for j in model.joints) or "none"
    return "\n".join([
        f"scene {model.scene.name}: {mesh.n_elements} {mesh.element.name} elements, "
        f"{mesh.n_nodes} nodes, {b.n} coordinates, {model.system.m} constraint equations",
        f"  L = {mesh.length:g} m, b x h = {b.section.b:g} x {b.section.h:g} m, "
        f"mass {mass:.6g} kg, E = {m.E:g} Pa, nu = {m.nu:g}, law {m.law}",
        f"  joints: {joints}; g = {model.scene.gravity.g:g} m/s^2",
        f"  {model.scene.solver.method}, {settings_line(model.scene)}",
        fastest_line(model.scene),
        f"  outputs: {', '.join(model.output_names)}",
    ])


def settings_line(scene) -> str:
    """What a run of ``scene`` integrates with, and which of it ``solver.accuracy`` chose."""
    options, chosen = SolverOptions.of(scene), chosen_settings(scene)
    # the BDF order is IDA's alone
    names = ("max_order", "rtol", "atol", "atol_v") if options.integrator == "ida" else (
        "rtol", "atol", "atol_v")
    keys = ", ".join(f"{k} {getattr(options, k):g}" for k in names)
    own = [k for k in ("integrator", *names) if k not in chosen]
    return (f"solver.accuracy {scene.solver.accuracy:g} m: {options.integrator}, {keys}"
            + (f" ({', '.join(own)} set by the scene)" if own else ""))


def fastest_line(scene) -> str:
    """The fastest mode the BDF order is chosen on (``solver.accuracy``, docs/scenes.md)."""
    damped = " (capped by material.damping)" if scene.material.damping > 0 else ""
    omega = fastest_frequency(scene.beam, scene.material)
    return f"  fastest mode BDF-5 would resolve: {omega:.4g} rad/s{damped}"
