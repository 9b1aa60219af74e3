"""Two co-simulation masters for the same coupling: libcosim (through libcosimpy) and a loop over
fmpy's FMU2Slave that follows libcosim's fixed-step algorithm step for step.

The coupling: the beam FMU's tip (tip_x, tip_y, tip_vx, tip_vy) feeds the PD controller FMU
(``pd_controller_fmu.py``), whose ``root_torque`` feeds the beam. libcosim's fixed-step
algorithm, as observed (and mirrored by :func:`fmpy_run`):

1. initialisation: both FMUs in initialisation mode; connected values are passed on (beam
   outputs at t = 0 to the controller, its output to the beam), then both leave it;
2. each step: every FMU steps from t_k with the inputs set before the step; then every
   connection passes the source's output *as read after its step* to the target. The
   controller's output read after step k was computed from the tip at t_k, so the beam's
   torque over step k + 1 is the PD law of the tip at t_k (Jacobi coupling, one step of lag).

Run as a script (``python cosim_masters.py BEAM.fmu CONTROLLER.fmu``) it runs the libcosim
master and prints the beam outputs as JSON; the test runs it in a subprocess, because libcosim
ends the whole process on an FMU error (an uncaught C++ exception in its worker thread).
"""

from __future__ import annotations

import json
import os
import shutil
import sys

import numpy as np

DT = 0.01  # s, communication step
STEPS = 30  # 0.3 s
GAINS = {"k": 5.0, "c": 2.0}  # N m/rad, N m s/rad: mild enough for the soft pendulum
TIP = ("tip_x", "tip_y", "tip_vx", "tip_vy")
OBSERVED = ("tip_x", "tip_y", "tip_vx", "tip_vy", "pin_fx", "pin_fy", "energy_total")


def libcosim_run(beam_fmu: str, controller_fmu: str) -> dict[str, list[float]]:
    """The coupling on libcosim; beam outputs at t = DT, 2 DT, .., STEPS DT."""
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    log_output_level(CosimLogLevel.ERROR)
    ns = int(round(DT * 1e9))  # libcosim counts time in integer nanoseconds
    execution = CosimExecution.from_step_size(ns)
    beam = execution.add_local_slave(CosimLocalSlave(beam_fmu, "beam"))
    ctrl = execution.add_local_slave(CosimLocalSlave(controller_fmu, "controller"))
    vb = {v.name.decode(): v.reference for v in execution.slave_variables(beam)}
    vc = {v.name.decode(): v.reference for v in execution.slave_variables(ctrl)}
    for name, value in GAINS.items():
        execution.real_initial_value(ctrl, vc[name], value)
    for name in TIP:
        execution.connect_real_variables(beam, vb[name], ctrl, vc[name])
    execution.connect_real_variables(ctrl, vc["root_torque"], beam, vb["root_torque"])
    observer = CosimObserver.create_time_series()
    execution.add_observer(observer)
    for name in OBSERVED:
        observer.start_time_series(beam, vb[name], CosimVariableType.REAL)
    if not execution.simulate_until(STEPS * ns):
        raise RuntimeError(f"libcosim stopped: {execution.status()}")
    out = {}
    for name in OBSERVED:
        # From step 1: libcosimpy 0.0.6 trims the samples by counting step numbers equal to 0,
        # so asking from step 0 drops the last sample. Step k is the state at t = k DT.
        times, steps, values = observer.time_series_real_samples(beam, vb[name], 1, STEPS)
        if list(steps) != list(range(1, STEPS + 1)):
            raise RuntimeError(f"{name}: libcosim returned steps {steps}")
        out[name] = list(values)
    out["time"] = [t * 1e-9 for t in times]
    return out


def fmpy_run(beam_fmu: str, controller_fmu: str) -> dict[str, np.ndarray]:
    """The same coupling with two FMU2Slave instances, in libcosim's order (module docstring)."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    slaves, folders = [], []
    try:
        for path, name in ((beam_fmu, "beam"), (controller_fmu, "controller")):
            md = read_model_description(path)
            folders.append(extract(path))
            fmu = FMU2Slave(guid=md.guid, unzipDirectory=folders[-1], instanceName=name,
                            modelIdentifier=md.coSimulation.modelIdentifier)
            fmu.instantiate()
            fmu.setupExperiment(startTime=0.0)
            slaves.append((fmu, {v.name: v.valueReference for v in md.modelVariables}))
        (beam, vb), (ctrl, vc) = slaves
        ctrl.setReal([vc[n] for n in GAINS], list(GAINS.values()))
        beam.enterInitializationMode()
        ctrl.enterInitializationMode()
        ctrl.setReal([vc[n] for n in TIP], beam.getReal([vb[n] for n in TIP]))
        beam.setReal([vb["root_torque"]], ctrl.getReal([vc["root_torque"]]))
        beam.exitInitializationMode()
        ctrl.exitInitializationMode()
        rows = [beam.getReal([vb[n] for n in OBSERVED])]
        for k in range(STEPS):
            beam.doStep(currentCommunicationPoint=k * DT, communicationStepSize=DT)
            ctrl.doStep(currentCommunicationPoint=k * DT, communicationStepSize=DT)
            torque = ctrl.getReal([vc["root_torque"]])  # read after its step, before the transfer
            # the beam's outputs after its step, before the new torque (libcosim reads them
            # there; the reactions feed through from the torque)
            rows.append(beam.getReal([vb[n] for n in OBSERVED]))
            ctrl.setReal([vc[n] for n in TIP], beam.getReal([vb[n] for n in TIP]))
            beam.setReal([vb["root_torque"]], torque)
        for fmu, _ in slaves:
            fmu.terminate()
    finally:
        for fmu, _ in slaves:
            fmu.freeInstance()
        for folder in folders:
            shutil.rmtree(folder, ignore_errors=True)
    table = np.array(rows)
    out = {n: table[:, i] for i, n in enumerate(OBSERVED)}
    out["time"] = DT * np.arange(STEPS + 1)
    return out


if __name__ == "__main__":
    print(json.dumps(libcosim_run(sys.argv[1], sys.argv[2])), flush=True)
    # Skip the exit handlers: pythonfmu 0.7's wrapper can abort at exit while its library is
    # still loaded (docs/fmu.md); the controller FMU has no guard against it, and the result
    # is out already.
    os._exit(0)
