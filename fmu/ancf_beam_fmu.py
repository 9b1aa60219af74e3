"""The ancf-beam FMI 2.0 co-simulation slave (pythonfmu). Its file stem is unique on purpose:
pythonfmu imports the slave module by stem.

Inside an FMU this file sits in ``resources/`` next to the bundled ``ancf_core``,
``casadi_models``, ``scene.toml`` and ``ancf_beam_bundle.py``, which makes the FMU run the code
it was built with while the host keeps its own.
The constructor only reads the scene and registers variables (the builder instantiates the
slave to write the model description); the model is built when initialisation ends, or when
an output is read in initialisation mode. No exception leaves a callback unlogged: errors are
logged and reported as a failed status (docs/fmu.md, "Errors").

pythonfmu 0.7 executes this file's source again for every new instance (to find the slave
class) in the namespace of the module imported first, and then takes the class from that
module: the top level must therefore be cheap and idempotent, and it must not use ``__file__``,
which stays that of the first FMU loaded in the process (fmpy deletes its folder after the run).
Each instance therefore loads the bundle of its own ``resources`` (:func:`bundle_of`).
"""

from __future__ import annotations

import dataclasses
import hashlib
import importlib.util
import json
import sys
import weakref
from pathlib import Path

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real, String
from pythonfmu.enums import Fmi2Status
from pythonfmu.default_experiment import DefaultExperiment

LOADER_PREFIX = "ancf_beam_bundle_"
"""Module name of a folder's bundle loader: this prefix and a digest of the folder."""

# live loaders by folder; setdefault: this top level runs again for every instance (docstring).
# Weak: a loader lives while an instance uses it; a long-lived host keeps none of freed ones.
_LOADERS = globals().setdefault("_LOADERS", weakref.WeakValueDictionary())


def bundle_of(folder: Path):
    """The bundle loader shipped in ``folder`` (an FMU's ``resources/``; a source checkout's
    ``fmu/`` for the builder), imported as a module of its own, its modules loaded from there.

    One per folder while an instance uses it: two runs of one FMU (fmpy extracts it afresh each
    time) or two different FMUs each run the code and the compiled libraries of their own
    extraction. Not in ``sys.modules``: the instances hold their loader, nothing else does.
    The key has the folder's inode too: a new extraction at a deleted one's path is another FMU.
    """
    folder = Path(folder).resolve()
    st = folder.stat()
    key = (str(folder), st.st_dev, st.st_ino)
    loader = _LOADERS.get(key)
    if loader is None:
        name = LOADER_PREFIX + hashlib.sha256(repr(key).encode()).hexdigest()[:16]
        spec = importlib.util.spec_from_file_location(name, folder / "ancf_beam_bundle.py")
        loader = importlib.util.module_from_spec(spec)
        sys.modules[name] = loader  # while it runs: its dataclasses look their module up there
        try:
            spec.loader.exec_module(loader)
        finally:
            del sys.modules[name]
        loader.load(folder)  # raises naming a missing package: the instance is not created
        _LOADERS[key] = loader
    return loader


class AncfBeam(Fmi2Slave):
    """A flexible planar ANCF beam (Omar & Shabana 2001), the scene bundled in the FMU."""

    author = "ancf-beam"
    log_categories = {**Fmi2Slave.log_categories,
                      "logRestarts": "the integrator's (re)starts, one message each"}
    description = ("Planar shear-deformable ANCF beam (Omar & Shabana 2001) on SUNDIALS; runs in "
                   "the host's Python >= 3.11 with the packages of resources/requirements.txt")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        folder = Path(self.resources) if self.resources else Path(__file__).resolve().parent
        self._bundle = bundle_of(folder)
        self._mods = self._bundle.attach(self, folder)
        with self._bundle.bundle_in_use():  # the scene's checks import from the bundle
            self.scene = self._mods["ancf_core.scene"].load_scene(folder / "scene.toml")
            mods = self._mods  # scene_parameters builds a scene: its checks import from here
            self._parameters = self._bundle.scene_parameters(
                self.scene, mods["ancf_core.model.parameters"], mods["ancf_core.scene.schema"])
            self._chosen = self._mods["ancf_core.engine.options"].chosen_settings(self.scene)
        self.modelName = "ancf_beam"
        s = self.scene.solver
        self.values = {}
        self._start = {}  # every variable's start value, by name
        self.units = {}
        self._causality = {}
        self._stage = "instantiated"  # -> initialising -> stepping -> terminated
        self._failure = None  # why the model could not be built (initialisation failed)
        self._inputs_changed = True
        self.stepper = None
        self._built_from = None  # the configured scene the stepper was built from
        self._initializing = False
        self._register_parameters()
        self.default_experiment = DefaultExperiment(0.0, s.t_end, s.dt_out, self.values["rtol"])
        self._register_inputs()
        for d in self._mods["ancf_core.model.outputs"].output_table(self.scene):
            if d.name != "time":
                self._add(Real, d.name, 0.0, d.unit, d.description,
                          Fmi2Causality.output, Fmi2Variability.continuous)
        self._reals = {v.value_reference: v.name for v in self.vars.values()
                       if isinstance(v, Real)}

    def get_real(self, vrs):
        """The Real variables ``vrs`` (SI units): while stepping the values published after
        the step, read at once (pythonfmu's per-variable getters cost ~4 us of a held 1 ms
        step); otherwise, or for a reference that is not a Real, pythonfmu's own."""
        if self._initializing or self._inputs_changed:
            return super().get_real(vrs)
        try:
            return [float(self.values[self._reals[vr]]) for vr in vrs]
        except KeyError:
            return super().get_real(vrs)

    def _add(self, kind, name, start, unit, description, causality, variability, settable=False):
        self.values[name] = start
        self._start[name] = start
        self.units[name] = unit
        self._causality[name] = causality
        setter = (lambda v, n=name: self._set(n, v)) if settable else None
        getter = (lambda n=name: self.values[n]) if settable else (lambda n=name: self._output(n))
        self.register_variable(kind(name, causality=causality, variability=variability,
                                    description=description, start=start if settable else None,
                                    getter=getter, setter=setter))

    def _set(self, name: str, value) -> None:
        self.values[name] = value
        if self._causality[name] == Fmi2Causality.input:
            self._inputs_changed = True

    def _refuse(self, vrs, values) -> str | None:
        """Why a set of these variables must be refused now (FMI 2.0, 4.2.4), or None."""
        import math

        for vr, value in zip(vrs, values):
            var = self.vars.get(vr)
            if var is None:
                return f"no variable has value reference {vr}"
            causality = self._causality.get(var.name)
            if causality == Fmi2Causality.output or var.setter is None:
                return f"{var.name} is an output: it cannot be set"
            if causality == Fmi2Causality.parameter and self._stage not in ("instantiated",
                                                                          "initialising"):
                return (f"{var.name} is a fixed parameter: it can only be set before "
                        f"initialisation ends (now: {self._stage})")
            if isinstance(value, float) and not math.isfinite(value):
                return f"{var.name} = {value!r}: not a finite number"
        return None

    def _guarded_set(self, kind: str, vrs, values) -> None:
        reason = self._refuse(vrs, values)
        if reason:
            self.log(f"set{kind} refused, nothing set: {reason}", Fmi2Status.error)
            return
        try:
            getattr(super(), f"set_{kind.lower()}")(vrs, values)
        except Exception as err:  # noqa: BLE001 - a type mismatch: an error, never Fatal
            self.log(f"set{kind} refused: {err}", Fmi2Status.error)

    def set_real(self, vrs, values):
        self._guarded_set("Real", vrs, values)

    def set_integer(self, vrs, values):
        self._guarded_set("Integer", vrs, values)

    def set_boolean(self, vrs, values):
        self._guarded_set("Boolean", vrs, values)

    def set_string(self, vrs, values):
        self._guarded_set("String", vrs, values)

    def _output(self, name: str) -> float:
        """An output's value; in initialisation mode the initial state's (model built on demand).

        The outputs are initial unknowns, so a master may read them before it ends
        initialisation (libcosim does, to pass them on to connected FMUs before their
        initialisation ends). Parameters set afterwards still count: the model is rebuilt at
        the end of initialisation if they changed.
        """
        try:
            if self._initializing and self.configured_scene() != self._built_from:
                self._build()
            if self._inputs_changed and self.stepper is not None:
                self._publish()  # the reactions are algebraic in the inputs: feedthrough
        except Exception as err:  # noqa: BLE001 - logged as an error, never raised (Fatal)
            self._log_build_error(err)
        return self.values[name]

    def _register_parameters(self) -> None:
        for p in self._parameters:  # one left to solver.accuracy: the chosen value
            start = float(self._chosen.get(p.key, getattr(getattr(self.scene, p.table), p.key)))
            self._add(Real, p.key, start, p.unit, p.description, Fmi2Causality.parameter,
                      Fmi2Variability.fixed, settable=True)
        for p in self._load_parameters(self.scene):
            self._add(Real, p.name, p.default, p.unit, p.description, Fmi2Causality.parameter,
                      Fmi2Variability.fixed, settable=True)
        b = self.scene.beam
        self._add(Integer, "elements", int(b.elements), None, "number of elements (structural)",
                  Fmi2Causality.parameter, Fmi2Variability.fixed, settable=True)
        self._add(String, "element", b.element, None,
                  "element type: shear, cable or shear_locking_free (structural)",
                  Fmi2Causality.parameter, Fmi2Variability.fixed, settable=True)

    def _register_inputs(self) -> None:
        for d in self._mods["ancf_core.model.outputs"].INPUTS:
            if d.name in self.scene.fmu.inputs:
                self._add(Real, d.name, 0.0, d.unit, d.description + ", held over a step",
                          Fmi2Causality.input, Fmi2Variability.continuous, settable=True)

    def configured_scene(self):
        """The bundled scene with the parameter values set by the importer (validated)."""
        # the scene's checks and its solver.accuracy import from the bundle, not the host
        with self._bundle.bundle_in_use():
            return self._configured_scene()

    def _load_parameters(self, scene):
        return self._bundle.load_parameters(scene, self._mods["ancf_core.model.parameters"])

    def _configured_scene(self):
        s = self.scene
        tables = {t: getattr(s, t) for t in ("beam", "material", "gravity", "solver")}
        for p in self._parameters:  # a tolerance at its chosen start stays chosen
            if self._chosen.get(p.key) != float(self.values[p.key]):
                tables[p.table] = dataclasses.replace(tables[p.table],
                                                      **{p.key: float(self.values[p.key])})
        tables["loads"] = self._mods["ancf_core.model.parameters"].with_numbers(
            s, {p.name: self.values[p.name] for p in self._load_parameters(s)}).loads
        tables["beam"] = dataclasses.replace(tables["beam"], elements=int(self.values["elements"]),
                                             element=str(self.values["element"]),
                                             area=None, second_moment=None)
        return dataclasses.replace(s, **tables)

    def _release_sys_path(self) -> None:
        """Take ``resources/`` off the host's ``sys.path``.

        pythonfmu's wrapper put it first there to import this module and leaves it; the host's
        next ``import ancf_core`` would get the bundled copy. Not done in the constructor: the
        builder instantiates the slave too and removes the folder from ``sys.path`` itself.
        """
        while self.resources and self.resources in sys.path:
            sys.path.remove(self.resources)

    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self._release_sys_path()
        self._bundle.guard_exit_crash(self.resources, self.modelName)

    def enter_initialization_mode(self):
        self._release_sys_path()
        self._initializing = True
        self._stage = "initialising"

    def exit_initialization_mode(self):
        self._initializing = False
        self._stage = "stepping"
        try:
            if self.configured_scene() != self._built_from:
                self._build()
        except Exception as err:  # noqa: BLE001 - the host must get a status, not a crash
            # logged at the error category: the FMU's binary (fmu/status_shim.c) returns
            # fmi2Error for this call, and every doStep refuses with the same reason
            self._log_build_error(err)
        return True

    def _log_build_error(self, err: Exception) -> None:
        """Log why the model could not be built, naming the FMU parameters whose value the
        scene schema refuses on its own, else (a problem of several keys together) those the
        importer set away from their start."""
        schema = self._mods["ancf_core.scene.schema"]
        keys = [(p.table, p.key) for p in self._parameters] + [("beam", "elements"),
                                                              ("beam", "element")]
        names = [k for t, k in keys if self._bundle.refused_alone(schema, t, k, self.values[k])]
        names = names or [k for _, k in keys if self.values[k] != self._start[k]]
        where = f" (FMU parameter(s) {', '.join(names)})" if names else ""
        self._failure = f"initialisation failed{where}: {err}"
        self.log(self._failure, Fmi2Status.error)

    def _build(self) -> None:
        """Build model and step engine from the configured scene; outputs at the initial state."""
        scene = self.configured_scene()
        self.stepper = None
        self._built_from = None
        self._failure = None
        mods = self._mods
        with self._bundle.bundle_in_use(), self._bundle.engine_messages_to(self):
            lib = Path(self.resources or ".") / "lib"  # compiled at `ancf fmu build`
            shipped = (lib,) if lib.is_dir() else ()  # this instance's, searched before the cache
            model = mods["ancf_core.model.build"].build_model(scene)
            registered = [d.name for d in mods["ancf_core.model.outputs"].output_table(self.scene)]
            if list(model.output_names) != registered:
                # e.g. elements changed the node index in the name of a second joint's reactions
                raise ValueError(f"with elements = {scene.beam.elements} the outputs would be "
                                 f"{list(model.output_names)[1:]}, not the FMU's "
                                 f"{registered[1:]}: build the FMU from a scene with that mesh")
            options = mods["ancf_core.engine.options"].SolverOptions.of(  # the build's integrator
                scene, integrator=self._chosen.get("integrator"))  # whatever rtol is set to
            self.stepper = mods["ancf_core.engine.stepper"].Stepper(model, options,
                                                                   shipped=shipped)
            self._published = model.output_names[1:]  # _publish's, every step
            self._built_from = scene
            self._publish()

    def do_step(self, current_time: float, step_size: float) -> bool:
        """One communication step. Refusals are logged as errors (fmi2Error through the FMU's
        binary); an integration failure is fmi2Discard: the FMU stays at the last
        communication point, from which a smaller step may be tried."""
        refusal = self._step_refusal(current_time, step_size)
        if refusal:
            self.log(f"doStep refused: {refusal}", Fmi2Status.error)
            return True
        try:
            # no bundle_in_use (a third of a held 1 ms step): tests/fmu/test_stepping_imports.py
            restarts = self.stepper.restarts
            self.stepper.step(step_size, self._inputs() if self._inputs_changed else None)
            self._inputs_changed = False
            self._publish()
            if self.stepper.restarts != restarts:
                self.log(f"integrator (re)started at t = {current_time}", Fmi2Status.ok,
                         "logRestarts")
        except Exception as err:  # noqa: BLE001 - Discard, never Fatal
            self.log(f"doStep from t = {current_time} by {step_size} s failed: {err}",
                     Fmi2Status.discard)
            return False
        return True

    def _step_refusal(self, current_time: float, step_size: float) -> str | None:
        if self._stage == "terminated":
            return "the FMU was terminated (fmi2Terminate); reset or free it"
        if self._stage != "stepping":
            return "initialisation has not ended (fmi2ExitInitializationMode)"
        if self._failure or self.stepper is None:
            return self._failure or "the model was not built"
        if not step_size > 0:
            return f"communicationStepSize = {step_size!r} must be > 0"
        if abs(current_time - self.stepper.t) > 1e-9 * max(1.0, abs(current_time)):
            return (f"currentCommunicationPoint = {current_time} but the FMU is at "
                    f"t = {self.stepper.t}")
        return None

    def _inputs(self) -> list[float]:
        return [float(self.values[d.name]) for d in self.stepper.model.inputs]

    def _publish(self) -> None:
        """Outputs at the current state with the inputs set now; no bundle_in_use (do_step)."""
        if self._inputs_changed:
            self.stepper.set_inputs(self._inputs())
        self.values.update(zip(self._published, self.stepper.outputs()[1:].tolist()))
        self._inputs_changed = False

    def terminate(self):
        # Release the model and integrator now, on the thread of the FMI calls, not at the
        # interpreter's finalisation (docs/fmu.md, "Non-Python hosts").
        import gc

        self.stepper = None
        self._built_from = None
        self._stage = "terminated"
        self._bundle.release(self)  # the last instance of the folder empties its caches
        gc.collect()  # the engine's CasADi buffers in cycles go now, not at finalisation

    def _get_fmu_state(self):
        state = {"values": dict(self.values)}
        if self.stepper is not None:
            st = self.stepper.get_state()
            state["stepper"] = {k: (v.tolist() if hasattr(v, "tolist") else v)
                                for k, v in st.items()}
        state["stage"] = self._stage
        return state

    def _set_fmu_state(self, state):
        """Restore values and integration state; the state carries its parameter values, so
        the model is rebuilt first if they differ from those this instance was built with
        (e.g. a state serialised by an instance with another E)."""
        try:
            self.values.update(state["values"])
            if "stepper" in state:
                if self.stepper is None or self.configured_scene() != self._built_from:
                    self._build()
                    self.values.update(state["values"])  # _build published the initial outputs
                self.stepper.set_state(state["stepper"])
            self._stage = state.get("stage", self._stage)
            self._inputs_changed = True
        except Exception as err:  # noqa: BLE001
            self.log(f"setFMUstate failed: {err}", Fmi2Status.error)

    @staticmethod
    def _fmu_state_to_bytes(state) -> bytes:
        return json.dumps(state).encode("utf-8")

    @staticmethod
    def _fmu_state_from_bytes(state: bytes):
        return json.loads(state.decode("utf-8"))
