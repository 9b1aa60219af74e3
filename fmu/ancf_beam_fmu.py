"""The ancf-beam FMI 2.0 co-simulation slave (pythonfmu). Its file stem is unique on purpose:
pythonfmu imports the slave module by stem.

Inside an FMU this file sits in ``resources/`` next to the bundled ``ancf_core``,
``casadi_models`` and ``scene.toml``; :func:`_bundled` imports the bundled packages even when
another version is installed, so the FMU runs the code it was built with.
The constructor only reads the scene and registers variables (the builder instantiates the
slave to write the model description); the model is built when initialisation ends. No
exception leaves a callback: errors are logged and reported as a failed status.
"""

from __future__ import annotations

import dataclasses
import importlib
import json
import sys
from pathlib import Path

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real, String
from pythonfmu.enums import Fmi2Status
from pythonfmu.default_experiment import DefaultExperiment

PACKAGES = ("casadi_models", "ancf_core")
MODULES = ("ancf_core.scene", "ancf_core.outputs", "ancf_core.model", "ancf_core.stepper")
"""What the slave runs; their imports come along (casadi, numpy, scipy, tqdm; no matplotlib)."""


def _bundled(folder: Path) -> dict:
    """Import :data:`MODULES` from the packages bundled in ``folder``, whatever else is loaded.

    Modules of the same names already in ``sys.modules`` are set aside during the import and
    put back afterwards, so this FMU and the host (or another FMU) each keep their own version.
    """
    if not all((folder / p / "__init__.py").exists() for p in PACKAGES):
        return {m: importlib.import_module(m) for m in MODULES}  # run from a source checkout
    saved = {k: sys.modules.pop(k) for k in list(sys.modules) if k.split(".")[0] in PACKAGES}
    sys.path.insert(0, str(folder))
    try:
        for m in MODULES:
            importlib.import_module(m)
        return {k: v for k, v in sys.modules.items() if k.split(".")[0] in PACKAGES}
    finally:
        sys.path.remove(str(folder))
        for k in [k for k in sys.modules if k.split(".")[0] in PACKAGES]:
            del sys.modules[k]
        sys.modules.update(saved)


_MODS = _bundled(Path(__file__).resolve().parent)
_scene = _MODS["ancf_core.scene"]
_outputs = _MODS["ancf_core.outputs"]

# (scene table, key, unit, description) of the physical parameters, settable before initialisation
PARAMETERS = (
    ("material", "E", "Pa", "Young's modulus"),
    ("material", "nu", "1", "Poisson's ratio"),
    ("material", "rho", "kg/m3", "mass density"),
    ("material", "damping", "s", "Kelvin-Voigt damping time constant"),
    ("gravity", "g", "m/s2", "gravity, acting along -y"),
    ("beam", "length", "m", "beam length"),
    ("beam", "width", "m", "cross-section width (out of plane)"),
    ("beam", "height", "m", "cross-section height (in plane)"),
    ("solver", "rtol", "1", "relative tolerance of the integrator"),
    ("solver", "atol", "1", "absolute tolerance of the integrator (m, m/s)"),
)


class AncfBeam(Fmi2Slave):
    """A flexible planar ANCF beam (Omar & Shabana 2001), the scene bundled in the FMU."""

    author = "ancf-beam"
    description = "Planar shear-deformable ANCF beam (Omar & Shabana 2001) on SUNDIALS"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        folder = Path(self.resources) if self.resources else Path(__file__).resolve().parent
        self.scene = _scene.load_scene(folder / "scene.toml")
        self.modelName = "ancf_beam"
        solver = self.scene.solver
        self.default_experiment = DefaultExperiment(0.0, solver.t_end, solver.dt_out, solver.rtol)
        self.values = {}
        self.units = {}
        self.stepper = None
        self._register_parameters()
        self._register_inputs()
        for d in _outputs.output_table(self.scene):
            if d.name != "time":
                self._add(Real, d.name, 0.0, d.unit, d.description,
                          Fmi2Causality.output, Fmi2Variability.continuous)

    def _add(self, kind, name, start, unit, description, causality, variability, settable=False):
        self.values[name] = start
        self.units[name] = unit
        setter = (lambda v, n=name: self.values.__setitem__(n, v)) if settable else None
        self.register_variable(kind(name, causality=causality, variability=variability,
                                    description=description, start=start if settable else None,
                                    getter=lambda n=name: self.values[n], setter=setter))

    def _register_parameters(self) -> None:
        for table, key, unit, text in PARAMETERS:
            start = float(getattr(getattr(self.scene, table), key))
            self._add(Real, key, start, unit, text, Fmi2Causality.parameter,
                      Fmi2Variability.fixed, settable=True)
        b = self.scene.beam
        self._add(Integer, "elements", int(b.elements), None, "number of elements (structural)",
                  Fmi2Causality.parameter, Fmi2Variability.fixed, settable=True)
        self._add(String, "element", b.element, None, "element type: shear or cable (structural)",
                  Fmi2Causality.parameter, Fmi2Variability.fixed, settable=True)

    def _register_inputs(self) -> None:
        for d in _outputs.INPUTS:
            if d.name in self.scene.fmu.inputs:
                self._add(Real, d.name, 0.0, d.unit, d.description + ", held over a step",
                          Fmi2Causality.input, Fmi2Variability.continuous, settable=True)

    def configured_scene(self):
        """The bundled scene with the parameter values set by the importer (validated)."""
        s = self.scene
        tables = {t: getattr(s, t) for t in ("beam", "material", "gravity", "solver")}
        for table, key, _, _ in PARAMETERS:
            tables[table] = dataclasses.replace(tables[table], **{key: float(self.values[key])})
        tables["beam"] = dataclasses.replace(tables["beam"], elements=int(self.values["elements"]),
                                             element=str(self.values["element"]),
                                             area=None, second_moment=None)
        return dataclasses.replace(s, **tables)

    def exit_initialization_mode(self):
        try:
            scene = self.configured_scene()
            model = _MODS["ancf_core.model"].build_model(scene)
            self.stepper = _MODS["ancf_core.stepper"].Stepper(model)
            self._publish()
        except Exception as err:  # noqa: BLE001 - the host must get a status, not a crash
            names = [key for table, key, _, _ in PARAMETERS if f"{table}.{key} =" in str(err)]
            names += [k for k in ("elements", "element") if f"beam.{k} =" in str(err)]
            where = f" (FMU parameter(s) {', '.join(names)})" if names else ""
            self.log(f"initialisation failed{where}: {err}", Fmi2Status.error)
            # pythonfmu 0.7 turns any exception into fmi2Fatal and ignores a False return here;
            # raising is the only way to stop the master from stepping an unbuilt model.
            raise
        return True

    def do_step(self, current_time: float, step_size: float) -> bool:
        try:
            if abs(current_time - self.stepper.t) > 1e-9 * max(1.0, abs(current_time)):
                raise RuntimeError(f"doStep at t = {current_time} but the FMU is at t = {self.stepper.t}")
            inputs = [self.values[d.name] for d in self.stepper.model.inputs]
            self.stepper.step(step_size, inputs)
            self._publish()
        except Exception as err:  # noqa: BLE001
            self.log(f"doStep failed: {err}", Fmi2Status.error)
            return False
        return True

    def _publish(self) -> None:
        y = self.stepper.outputs()
        for name, value in zip(self.stepper.model.output_names[1:], y[1:]):
            self.values[name] = float(value)

    def _get_fmu_state(self):
        state = {"values": dict(self.values)}
        if self.stepper is not None:
            st = self.stepper.get_state()
            state["stepper"] = {k: (v.tolist() if hasattr(v, "tolist") else v) for k, v in st.items()}
        return state

    def _set_fmu_state(self, state):
        import numpy as np

        self.values.update(state["values"])
        if "stepper" in state and self.stepper is not None:
            st = dict(state["stepper"])
            for k in ("x", "z", "u"):
                st[k] = np.asarray(st[k], float)
            self.stepper.set_state(st)

    @staticmethod
    def _fmu_state_to_bytes(state) -> bytes:
        return json.dumps(state).encode("utf-8")

    @staticmethod
    def _fmu_state_from_bytes(state: bytes):
        return json.loads(state.decode("utf-8"))
