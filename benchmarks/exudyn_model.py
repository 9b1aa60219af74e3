"""Exudyn's side of the peer comparison (benchmarks/exudyn_peer.py): the pendulum as
ObjectANCFCable2D elements, its generalized-alpha run, and a check of the installed binary's
strain measures. Exudyn is the optional extra ``bench``; only the peer study imports this."""

from __future__ import annotations

import time

import numpy as np

SPECTRAL_RADIUS = 0.9  # Exudyn's default; < 1 is required for its index-3 constraints
OUT_TIMES = np.linspace(0.0, 1.0, 101)  # s, the tip sensor's times (every 0.01 s)


def exudyn_pendulum(scene, user_strains: bool = False):
    """Exudyn model of ``scene``: (SystemContainer, mbs, tip sensor), assembled.

    ``user_strains=True`` replaces Exudyn's strain measures by ours through its axial-force and
    bending-moment user functions (Python, slow): a check that the model difference is the strain.
    """
    import exudyn as exu
    from exudyn.beams import GenerateBeamElementsAlongLine
    from exudyn.itemInterface import ObjectANCFCable2D, SensorNode

    beam, mat = scene.beam, scene.material
    if beam.angle != 0.0 or tuple(beam.origin) != (0.0, 0.0) or scene.loads:
        raise ValueError(f"scene {scene.name!r}: only a horizontal beam at the origin is modelled")
    A, I = beam.width * beam.height, beam.width * beam.height**3 / 12
    EA, EI = mat.E * A, mat.E * I
    extra = {}
    if user_strains:  # our energy density in Exudyn's strains: eps = lam - 1, kappa = kappa_E
        def axial(mbs, t, i, x, eps, eps_t, eps0, ea, da, kappa, kappa_t, kappa0):
            lam = 1.0 + eps  # dW/d(lam) of 1/2 EA ((lam^2-1)/2)^2 + 1/2 EI (kappa/lam)^2
            return EA * 0.5 * (lam * lam - 1.0) * lam - EI * kappa * kappa / lam**3

        def bending(mbs, t, i, x, kappa, kappa_t, kappa0, ei, db, eps, eps_t, eps0):
            return EI * kappa / (1.0 + eps) ** 2

        extra = {"axialForceUserFunction": axial, "bendingMomentUserFunction": bending}
    SC = exu.SystemContainer()
    mbs = SC.AddSystem()
    template = ObjectANCFCable2D(massPerLength=mat.rho * A, bendingStiffness=EI,
                                 axialStiffness=EA, **extra)
    made = GenerateBeamElementsAlongLine(
        mbs, [0.0, 0.0, 0.0], [beam.length, 0.0, 0.0], beam.elements, template,
        gravity=[0.0, -scene.gravity.g, 0.0], groundConstraintsStart=[1, 1, 0, 0])
    sensor = mbs.AddSensor(SensorNode(nodeNumber=made["nodes"][-1], storeInternal=True,
                                      writeToFile=False,
                                      outputVariableType=exu.OutputVariableType.Position))
    mbs.Assemble()
    return SC, mbs, sensor


def exudyn_settings(h: float, options: dict | None = None):
    """SimulationSettings: fixed step ``h`` (s) to t = 1 s, no output but the sensor."""
    import exudyn as exu

    o = {"spectral_radius": SPECTRAL_RADIUS, "modified_newton": True, "linear": "EigenSparse",
         **(options or {})}
    ss = exu.SimulationSettings()
    ti = ss.timeIntegration
    ti.endTime, ti.numberOfSteps, ti.verboseMode = 1.0, int(round(1.0 / h)), 0
    ti.generalizedAlpha.spectralRadius = o["spectral_radius"]
    ti.newton.useModifiedNewton = o["modified_newton"]
    ss.linearSolver.solverType = getattr(exu.LinearSolverType, o["linear"])
    ss.solution.file.write = False  # formerly solutionSettings.writeSolutionToFile
    ss.solution.sensors.writePeriod = OUT_TIMES[1]
    return ss


def run_exudyn(scene, h: float, options: dict | None = None, user_strains: bool = False) -> dict:
    """One Exudyn run: CPU of SolveDynamic (s), of building + Assemble (s), tip (N, 2) (m)."""
    import exudyn as exu

    c0 = time.process_time()
    SC, mbs, sensor = exudyn_pendulum(scene, user_strains)
    setup = time.process_time() - c0
    ss = exudyn_settings(h, options)
    solver = getattr(exu.DynamicSolverType, (options or {}).get("solver", "GeneralizedAlpha"))
    c1 = time.process_time()
    mbs.SolveDynamic(ss, solverType=solver)
    cpu = time.process_time() - c1
    data = np.asarray(mbs.GetSensorStoredData(sensor))
    if data.shape[0] != OUT_TIMES.size or np.abs(data[:, 0] - OUT_TIMES).max() > 1e-9:
        raise RuntimeError(f"Exudyn sensor times {data[:3, 0]}... are not the output times")
    it = mbs.sys["dynamicSolver"].it
    del SC
    return {"cpu_s": cpu, "setup_cpu_s": setup, "steps": int(it.currentStepIndex - 1),
            "newton": int(it.newtonStepsCount), "jacobians": int(it.newtonJacobiCount),
            "tip": data[:, 1:3]}


def exudyn_strain_measures() -> dict:
    """Which strain measures the installed ObjectANCFCable2D uses, read off its elastic forces.

    One element (l = 0.1 m) stretched and bent: Exudyn's ODE2 right-hand side against the central
    difference gradient of U = 1/2 int (EA eps^2 + EI kappa^2) dx for candidate measures (relative
    max difference; ~1e-11 is a match); and its mass matrix against the consistent Hermite mass.
    """
    import exudyn as exu
    from exudyn.itemInterface import NodePoint2DSlope1, ObjectANCFCable2D

    l, EA, EI = 0.1, 1120.0, 0.5973
    SC = exu.SystemContainer()
    mbs = SC.AddSystem()
    nodes = [mbs.AddNode(NodePoint2DSlope1(referenceCoordinates=[x, 0, 1, 0])) for x in (0, l)]
    mbs.AddObject(ObjectANCFCable2D(nodeNumbers=nodes, length=l, massPerLength=1.0,
                                    bendingStiffness=EI, axialStiffness=EA))
    mbs.Assemble()
    q = np.array([0.01, -0.02, 0.3, 0.25, 1.1 * l, 0.03, 0.9, -0.4])
    solver, ss = exu.MainSolverStatic(), exu.SimulationSettings()
    ss.staticSolver.verboseMode = 0
    solver.InitializeSolver(mbs, ss)
    mbs.systemData.SetODE2Coordinates(list(q - [0, 0, 1, 0, l, 0, 1, 0]),
                                      configuration=exu.ConfigurationType.Current)
    solver.ComputeODE2RHS(mbs)
    force = -np.asarray(solver.GetSystemResidual())[:8]
    S1 = lambda s: np.array([-6 * s + 6 * s**2, l - 4 * l * s + 3 * l * s**2, 6 * s - 6 * s**2,
                             -2 * l * s + 3 * l * s**2]) / l  # d/dx of the Hermite cubics
    S2 = lambda s: np.array([-6 + 12 * s, -4 * l + 6 * l * s, 6 - 12 * s, -2 * l + 6 * l * s]) / l**2

    def energy(e, axial, p, n_axial, n_bend):  # kappa = r' x r'' / |r'|^p
        U = 0.0
        for n, bend in ((n_axial, False), (n_bend, True)):
            xs, ws = np.polynomial.legendre.leggauss(n)
            for s, w in zip((xs + 1) / 2, ws * l / 2):
                rx, rxx = (np.array([S(s) @ e[0::2], S(s) @ e[1::2]]) for S in (S1, S2))
                lam = np.linalg.norm(rx)
                U += w * 0.5 * (EI * ((rx[0] * rxx[1] - rx[1] * rxx[0]) / lam**p) ** 2 if bend
                                else EA * axial(lam) ** 2)
        return U

    candidates = {
        "eps = |r'| - 1, kappa = r' x r'' / |r'|^2 (Exudyn's source), 5 / 3 Gauss points":
            (lambda lam: lam - 1, 2, 5, 3),
        "eps = |r'| - 1, kappa = r' x r'' / |r'|^3, 5 / 3 Gauss points": (lambda lam: lam - 1, 3, 5, 3),
        "ours: eps = (|r'|^2 - 1) / 2, kappa = r' x r'' / |r'|^3, 5 / 5 Gauss points":
            (lambda lam: (lam**2 - 1) / 2, 3, 5, 5)}
    out = {}
    for name, args in candidates.items():
        g = [(energy(q + 1e-6 * u, *args) - energy(q - 1e-6 * u, *args)) / 2e-6 for u in np.eye(8)]
        out[name] = float(np.abs(np.array(g) - force).max() / np.abs(force).max())
    solver.ComputeMassMatrix(mbs)  # against the consistent Hermite mass rho A int S'S dx (rho A = 1)
    m4 = l / 420 * np.array([[156, 22 * l, 54, -13 * l], [22 * l, 4 * l * l, 13 * l, -3 * l * l],
                             [54, 13 * l, 156, -22 * l], [-13 * l, -3 * l * l, -22 * l, 4 * l * l]])
    M = np.kron(m4, np.eye(2))
    out["mass matrix = rho A l/420 [156, 22 l, ...] (x) I2"] = float(
        np.abs(np.asarray(solver.GetSystemMassMatrix())[:8, :8] - M).max() / np.abs(M).max())
    return out
