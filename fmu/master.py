"""An fmpy master for one instance of an FMU: the one loop the example, the benchmark and the
tests drive FMUs with.

:class:`Unpacked` extracts an FMU once; :class:`Instance` is one FMI 2.0 co-simulation
instance through :class:`fmpy.fmi2.FMU2Slave`, with its log messages kept (debug logging on).
"""

from __future__ import annotations

import shutil
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE


class Unpacked:
    """An FMU extracted once; instances share the folder, which is removed by :meth:`close`."""

    def __init__(self, path: Path):
        self.path = Path(path)
        self.md = read_model_description(str(path))
        self.folder = extract(str(path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.types = {v.name: v.type for v in self.md.modelVariables}
        self.outputs = [v.name for v in self.md.modelVariables if v.causality == "output"]

    def instance(self, name: str = "beam", logging: bool = True) -> Instance:
        """A new, instantiated (not yet initialised) instance (``logging``: debug logging)."""
        return Instance(self, name, logging)

    def close(self) -> None:
        shutil.rmtree(self.folder, ignore_errors=True)


@dataclass
class Instance:
    """One co-simulation instance: fmi2Instantiate .. fmi2FreeInstance, log messages kept."""

    fmu: Unpacked
    name: str
    logging: bool = True
    messages: list = field(default_factory=list)

    def __post_init__(self) -> None:
        md = self.fmu.md
        self.slave = FMU2Slave(guid=md.guid, unzipDirectory=self.fmu.folder,
                               modelIdentifier=md.coSimulation.modelIdentifier,
                               instanceName=self.name)
        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.logger = fmi2CallbackLoggerTYPE(self._log)
        self.slave.instantiate(callbacks=self._callbacks, loggingOn=self.logging)
        self.t = 0.0

    def _log(self, env, instance, status, category, message) -> None:
        self.messages.append((int(status), message.decode("utf-8", "replace")))

    def set(self, **values) -> None:
        """Set variables by name: Real, Integer or String by their declared type."""
        for name, value in values.items():
            kind = self.fmu.types[name]
            vr = [self.fmu.vr[name]]
            if kind == "Real":
                self.slave.setReal(vr, [float(value)])
            elif kind == "Integer":
                self.slave.setInteger(vr, [int(value)])
            else:
                self.slave.setString(vr, [str(value)])

    def get(self, names) -> np.ndarray:
        """Current values of Real variables."""
        return np.array(self.slave.getReal([self.fmu.vr[n] for n in names]))

    def initialize(self, **start) -> None:
        """setupExperiment, parameters ``start``, enter and exit initialisation mode."""
        self.slave.setupExperiment(startTime=0.0)
        self.set(**start)
        self.slave.enterInitializationMode()
        self.slave.exitInitializationMode()
        self.t = 0.0

    def run(self, t_end: float, h: float, inputs=None, controller=None) -> np.ndarray:
        """Step by ``h`` (s) up to ``t_end`` (s) with constant ``inputs`` (name -> value), or
        with ``controller(t, outputs) -> inputs`` (outputs by name) before every step.

        Returns the outputs at the current time and after every step as a structured array
        (``time`` first), the layout of ``fmpy.simulate_fmu`` and of :class:`Results`.
        """
        if inputs:
            self.set(**inputs)
        n = int(round((t_end - self.t) / h))
        names = self.fmu.outputs
        vrs = [self.fmu.vr[name] for name in names]
        y = self.slave.getReal(vrs)
        rows = [(self.t, *y)]
        for k in range(n):
            if controller is not None:
                self.set(**controller(self.t, dict(zip(names, y))))
            self.slave.doStep(currentCommunicationPoint=self.t, communicationStepSize=h)
            self.t = self.t + h
            y = self.slave.getReal(vrs)
            rows.append((self.t, *y))
        return np.array(rows, dtype=[(n_, float) for n_ in ["time", *names]])

    def free(self) -> None:
        self.slave.terminate()
        self.slave.freeInstance()
