"""Shared pieces of the FMU tests: building, an fmpy master for one instance, direct references.

The FMU tests import fmpy as the master (pythonfmu's own integration tests do the same). Each
test module builds its FMUs once (module-scoped fixtures into ``tmp_path_factory``); an
:class:`Instance` is one fmi2 co-simulation instance driven through :class:`fmpy.fmi2.FMU2Slave`
with its log messages collected.
"""

from __future__ import annotations

import shutil
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE

from ancf_core.scene import load_scene
from ancf_core.simulate import simulate
from fmu.build import build_fmu

REPO = Path(__file__).resolve().parents[2]
SCENES = REPO / "examples" / "scenes"
PENDULUM_6EL = SCENES / "pendulum_6el.toml"
CANTILEVER = SCENES / "cantilever_tip_force.toml"


PINNED = ("solver.rtol=1e-6", "solver.atol=1e-8")
"""The integrator tolerances every measured constant in tests/fmu refers to. Pinned here, so
that a change of the scenes' default tolerances does not silently move what they mean."""


def scene_of(scene=None, overrides=()):
    """The scene as the FMU tests use it: :data:`PINNED` tolerances, then ``overrides``."""
    return load_scene(scene, overrides=[*PINNED, *overrides])


def build(tmp_path_factory, name: str, scene=None, overrides=()) -> Path:
    """Build the FMU of a scene file (None: the embedded pendulum) into a fresh folder."""
    return build_fmu(scene, tmp_path_factory.mktemp(name) / f"{name}.fmu",
                     overrides=[*PINNED, *overrides])


def direct(scene=None, overrides=()):
    """The direct ``simulate()`` run of the same scene (outputs by name)."""
    return simulate(scene_of(scene, overrides), progress=False)


class Unpacked:
    """An FMU extracted once; instances share the folder, which is removed by :meth:`close`."""

    def __init__(self, path: Path):
        self.path = Path(path)
        self.md = read_model_description(str(path))
        self.folder = extract(str(path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.types = {v.name: v.type for v in self.md.modelVariables}
        self.outputs = [v.name for v in self.md.modelVariables if v.causality == "output"]

    def instance(self, name: str = "beam") -> Instance:
        """A new, instantiated (not yet initialised) instance."""
        return Instance(self, name)

    def close(self) -> None:
        shutil.rmtree(self.folder, ignore_errors=True)


@dataclass
class Instance:
    """One co-simulation instance: fmi2Instantiate .. fmi2FreeInstance, log messages kept."""

    fmu: Unpacked
    name: str
    messages: list = field(default_factory=list)

    def __post_init__(self) -> None:
        md = self.fmu.md
        self.slave = FMU2Slave(guid=md.guid, unzipDirectory=self.fmu.folder,
                               modelIdentifier=md.coSimulation.modelIdentifier,
                               instanceName=self.name)
        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.logger = fmi2CallbackLoggerTYPE(self._log)
        self.slave.instantiate(callbacks=self._callbacks, loggingOn=True)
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

    def run(self, t_end: float, h: float, inputs=None) -> np.ndarray:
        """Step by ``h`` (s) up to ``t_end`` (s) with constant ``inputs`` (name -> value).

        Returns the outputs at the current time and after every step as a structured array
        (``time`` first), the layout of ``fmpy.simulate_fmu`` and of :class:`Results`.
        """
        if inputs:
            self.set(**inputs)
        n = int(round((t_end - self.t) / h))
        rows = [(self.t, *self.get(self.fmu.outputs))]
        for k in range(n):
            self.slave.doStep(currentCommunicationPoint=self.t, communicationStepSize=h)
            self.t = self.t + h
            rows.append((self.t, *self.get(self.fmu.outputs)))
        names = ["time", *self.fmu.outputs]
        return np.array(rows, dtype=[(n_, float) for n_ in names])

    def free(self) -> None:
        self.slave.terminate()
        self.slave.freeInstance()


def unit_scales(results, names) -> dict[str, float]:
    """Largest |value| of the direct run per unit: the size of that kind of quantity.

    An output that is zero or conserved (the total energy) carries the integration error of
    the quantities it is computed from, so its tolerance scales with their size, not its own.
    """
    scales: dict[str, float] = {}
    for name in names:
        unit = results.units[name]
        scales[unit] = max(scales.get(unit, 0.0), float(np.max(np.abs(results[name]))))
    return scales
