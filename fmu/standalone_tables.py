"""What a standalone FMU declares and what its C reads: the model description, taken from the
Python FMU's own slave (:class:`fmu.ancf_beam_fmu.AncfBeam`, the same variables, value
references, units, descriptions, parameters and dependencies, completed as :mod:`fmu.build`
completes it), and the C tables of those variables, of the parameters' ranges (from the scene
schema's rules) and of the integrator (from the scene's solver options).

Parameter roles (:data:`ROLES`, ``ROLE_*`` in the C): an entry of the model's parameter vector u (``E``,
``g``, ``damping``, the loads: runtime numbers of the compiled code), a tolerance (``rtol``,
``atol``, ``accuracy``: they choose the driver's settings at initialisation, as
:func:`ancf_core.engine.accuracy.settings_for` does), or structural (``nu``, ``rho``, the
section, the mesh: constants of the generated code, so a value other than the built one is
refused at initialisation with the ``--set`` that builds it).
"""

from __future__ import annotations

import dataclasses
import math
import shutil
import tempfile
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

import numpy as np

import ancf_core
import casadi_models
from ancf_core.engine import accuracy
from ancf_core.engine.backends import CORRECTION_ATOL_FACTOR, MULTIPLIER_ATOL
from ancf_core.scene import dump_scene
from ancf_core.scene import schema as scene_schema
from fmu import build as python_fmu
from fmu.ancf_beam_bundle import scene_parameters
from fmu.ancf_beam_bundle import load_parameters

ROLES = {"u": 0, "rtol": 1, "atol": 2, "accuracy": 3, "fixed": 4, "input": 5, "output": 6}
TYPES = {"Real": 0, "Integer": 1, "String": 2}
INTEGRATOR_CODES = {"ida": 0, "bathe": 1, "generalized_alpha": 2}


def model_description(scene) -> ET.Element:
    """The Python FMU's model description of ``scene`` (its slave instantiated as pythonfmu's
    builder does, then :func:`fmu.build.complete_model_description`), declared standalone:
    ``needsExecutionTool="false"``, state get/set/serialisation, several instances."""
    from pythonfmu.builder import get_model_description

    with tempfile.TemporaryDirectory(prefix="ancf_standalone_md_") as tmp:
        tmp = Path(tmp)
        shutil.copy2(python_fmu.SLAVE, tmp / python_fmu.SLAVE.name)
        shutil.copy2(python_fmu.BUNDLE, tmp / python_fmu.BUNDLE.name)
        (tmp / "scene.toml").write_text(dump_scene(scene))
        for package in (casadi_models, ancf_core):  # the slave runs a bundle, as in its FMU
            source = Path(package.__file__).parent
            shutil.copytree(source, tmp / source.name,
                            ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
        _, root = get_model_description(tmp / python_fmu.SLAVE.name, "ancf_beam_fmu",
                                        "AncfBeam")
        fmu = tmp / "md.fmu"
        with zipfile.ZipFile(fmu, "w") as z:
            z.writestr("modelDescription.xml", ET.tostring(root, encoding="UTF-8"))
        python_fmu.complete_model_description(fmu, python_fmu._units(scene),
                                              python_fmu._dependencies(scene))
        with zipfile.ZipFile(fmu) as z:
            root = ET.fromstring(z.read("modelDescription.xml"))
    root.set("generationTool", "ancf-beam standalone (fmu/standalone.py)")
    root.set("description", "Planar shear-deformable ANCF beam (Omar & Shabana 2001) on SUNDIALS; "
                            "a C binary that needs no Python")
    cosim = root.find("CoSimulation")
    cosim.attrib.update(needsExecutionTool="false", canGetAndSetFMUstate="true",
                        canSerializeFMUstate="true", canBeInstantiatedOnlyOncePerProcess="false",
                        canHandleVariableCommunicationStepSize="true",
                        canNotUseMemoryManagementFunctions="true")
    ET.indent(root)
    return root


def variables(root: ET.Element) -> list[dict]:
    """The model description's variables in value-reference order: name, type, causality,
    start (as text)."""
    out = []
    for sv in root.find("ModelVariables"):
        kind = next(iter(sv))
        out.append({"name": sv.get("name"), "vr": int(sv.get("valueReference")),
                    "type": kind.tag, "causality": sv.get("causality"),
                    "start": kind.get("start")})
    out.sort(key=lambda v: v["vr"])
    if [v["vr"] for v in out] != list(range(len(out))):
        raise ValueError("the slave's value references are not 0 ... n-1: the C tables index "
                         "variables by value reference")
    return out


def interval(rule, key: str):
    """(lo, lo_open, hi, hi_open, message) of a schema range ``rule`` of ``key``, None without
    one: the interval among the schema's shapes that agrees with the rule on probes at and
    beside each bound, the message the rule gives a refused value. Raises ValueError when no
    shape agrees (a new rule needs its shape here)."""
    if rule is None:
        return None
    m = scene_schema.NU_MARGIN
    shapes = [(0.0, True, math.inf, True), (0.0, False, math.inf, True),
              (1.0, False, math.inf, True),
              (-1.0 + m, True, 0.5 - m, True), (0.0, True, scene_schema.E_MAX, False),
              (0.0, True, scene_schema.RHO_MAX, False)]
    for lo, lo_open, hi, hi_open in shapes:
        probes = [lo, np.nextafter(lo, -math.inf), np.nextafter(lo, math.inf), -1e300, 1e300]
        if math.isfinite(hi):
            probes += [hi, np.nextafter(hi, -math.inf), np.nextafter(hi, math.inf)]

        def inside(x, lo=lo, lo_open=lo_open, hi=hi, hi_open=hi_open):
            return (x > lo if lo_open else x >= lo) and (x < hi if hi_open else x <= hi)

        if all((rule(float(x)) is None) == inside(float(x)) for x in probes):
            bad = next(float(x) for x in probes if not inside(float(x)))
            return lo, lo_open, hi, hi_open, rule(bad)
    raise ValueError(f"{key}: the schema's range rule has no interval shape in "
                     f"fmu.standalone_tables.interval")


def _c_string(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'


def _c_doubles(values) -> str:
    return "{" + ", ".join(repr(float(v)) if math.isfinite(v) else
                           ("HUGE_VAL" if v > 0 else "-HUGE_VAL") for v in values) + "}"


def _c_ints(values) -> str:
    values = [int(v) for v in values]
    return "{" + ", ".join(map(str, values or [0])) + "}"


def parameter_facts(scene, model) -> dict[str, dict]:
    """Per FMU parameter name: its role, u slot, scene key and range rule."""
    slots = {p.name: i for i, p in enumerate(model.parameters)}
    chosen = accuracy.chosen_settings(scene)
    facts = {}
    for p in scene_parameters(scene):
        name = p.key
        role = "u" if name in slots else name if name in ("rtol", "atol", "accuracy") \
            else "fixed"
        # the start as the slave holds it (the XML's has 16 digits, a chosen rtol needs 17)
        start = float(chosen.get(name, getattr(getattr(scene, p.table), name)))
        facts[name] = {"role": role, "slot": slots.get(name, -1), "start": start,
                       "key": f"{p.table}.{p.key}",
                       "rule": interval(scene_schema.SCHEMA[p.table][p.key].rule,
                                        f"{p.table}.{p.key}")}
    for p in load_parameters(scene):
        facts[p.name] = {"role": "u", "slot": slots[p.name], "key": p.key, "rule": None,
                         "start": float(p.default)}
    beam = scene_schema.SCHEMA["beam"]
    facts["elements"] = {"role": "fixed", "slot": -1, "key": "beam.elements",
                         "start": float(scene.beam.elements),
                         "rule": interval(beam["elements"].rule, "beam.elements")}
    facts["element"] = {"role": "fixed", "slot": -1, "key": "beam.element", "start": 0.0,
                        "rule": (0.0, False, 0.0, False, beam["element"].rule(""))}
    return facts


def c_tables(scene, model, dae, settings, root: ET.Element) -> str:
    """The C definitions ``fmu/fmi2_cosim.c`` reads (its ``FMU_*`` and ``fmu_*`` names) for
    ``scene``, its built ``model``, implicit ``dae``, the integrator's
    :class:`ancf_core.engine.backends.Settings` and the model description ``root``. The fastest
    mode is stored per sqrt(Pa): it scales as sqrt(E) (the element's stiffness is linear in E),
    so the C chooses the tolerances for any E as :func:`ancf_core.engine.accuracy.settings_for`
    does."""
    variables_ = variables(root)
    facts = parameter_facts(scene, model)
    outputs = list(model.output_names[1:])
    inputs = [d.name for d in model.inputs]
    slots = {p.name: i for i, p in enumerate(model.parameters)}
    rules = []
    rows = []
    for v in variables_:
        name, causality = v["name"], v["causality"]
        if causality == "output":
            role, slot, key, rule = "output", outputs.index(name), name, None
        elif causality == "input":
            role, slot, key, rule = "input", slots[name], name, None
        else:
            f = facts[name]
            role, slot, key, rule = f["role"], f["slot"], f["key"], f["rule"]
        index = -1
        if rule is not None:
            index = len(rules)
            rules.append(rule)
        start = v["start"]
        number = facts[name]["start"] if name in facts else 0.0
        if name in facts and v["type"] == "Real":
            start = repr(number)  # the structural message shows the built value so
        rows.append(f"  {{{_c_string(name)}, {TYPES[v['type']]}, {ROLES[role]}, {slot}, "
                    f"{repr(number)}, {_c_string(start or '')}, {_c_string(key)}, {index}}},")
    rule_rows = [f"  {{{_c_doubles([lo])[1:-1]}, {int(lo_open)}, {_c_doubles([hi])[1:-1]}, "
                 f"{int(hi_open)}, {_c_string(msg)}}}," for lo, lo_open, hi, hi_open, msg in rules]
    s = scene.solver
    chosen = accuracy.chosen_settings(scene)  # the integrator among them is fixed from here on
    # undamped: the C takes the damped limit itself, for the damping set at the importer
    bound = accuracy.fastest_frequency(scene.beam, dataclasses.replace(scene.material,
                                                                       damping=0.0))
    pivot = model.pivot
    lower, upper = settings.band if settings.band is not None else (-1, -1)
    coef = _coefficients(settings)
    e0 = np.asarray(model.beam.e0, float).ravel()
    lines = [
        "/* generated by fmu/standalone_tables.py from the scene and its Python FMU's slave */",
        f"#define FMU_GUID {_c_string(root.get('guid'))}",
        f"#define FMU_MODEL_NAME {_c_string(root.get('modelName'))}",
        f"#define FMU_N {dae.size}", f"#define FMU_NE {e0.size}",
        f"#define FMU_NU {len(model.parameters)}", f"#define FMU_NOUT {len(outputs)}",
        f"#define FMU_NV {len(variables_)}", f"#define FMU_NRULES {max(len(rules), 1)}",
        f"#define FMU_NIN {len(inputs)}",
        f"#define FMU_LBAND {lower}", f"#define FMU_UBAND {upper}",
        f"#define FMU_EXPLICIT {int(dae.explicit)}",
        f"#define FMU_INTEGRATOR {INTEGRATOR_CODES[settings.integrator]}",
        f"#define FMU_STEP {repr(float(settings.step or 0.0))}",
        f"#define FMU_MAX_STEPS {int(settings.max_steps)}L",
        f"#define FMU_NALG {len(settings.algebraic)}",
        f"#define FMU_NPOS {len(settings.positions)}",
        f"#define FMU_JUMP_IN_PLACE {int(settings.integrator != 'ida' and dae.form == 'index1')}",
        f"#define FMU_Z_EXACT {int(bool(dae.z_exact))}",
        f"#define FMU_T_END {repr(float(s.t_end))}",
        f"#define FMU_BATHE_ERROR_FACTOR {repr(accuracy.BATHE_ERROR_FACTOR)}",
        f"#define FMU_BATHE_STEP_PER_CBRT_RTOL {repr(accuracy.BATHE_STEP_PER_CBRT_RTOL)}",
        f"#define FMU_BATHE_VELOCITY_STEPS {repr(accuracy.BATHE_VELOCITY_STEPS)}",
        f"#define FMU_BATHE_DURATION_EXPONENT {repr(accuracy.BATHE_DURATION_EXPONENT)}",
        f"#define FMU_LENGTH {repr(float(scene.beam.length))}",
        f"#define FMU_FASTEST_PER_SQRT_E {repr(bound / math.sqrt(scene.material.E))}",
        f"#define FMU_DAMPED_LIMIT {repr(2.0 * math.cos(accuracy.DAMPED_SECTOR))}",
        f"#define FMU_LOW_ORDER_ABOVE {repr(accuracy.LOW_ORDER_ABOVE)}",
        f"#define FMU_RTOL_PER_ACCURACY_2 {repr(accuracy.RTOL_PER_ACCURACY[2])}",
        f"#define FMU_RTOL_PER_ACCURACY_5 {repr(accuracy.RTOL_PER_ACCURACY[5])}",
        f"#define FMU_VELOCITY_RATIO_2 {repr(accuracy.VELOCITY_RATIO[2])}",
        f"#define FMU_VELOCITY_RATIO_5 {repr(accuracy.VELOCITY_RATIO[5])}",
        # the [solver] keys the scene leaves to solver.accuracy, and what it sets itself
        f"#define FMU_CHOSEN_ORDER {int('max_order' in chosen)}",
        f"#define FMU_CHOSEN_RTOL {int('rtol' in chosen)}",
        f"#define FMU_CHOSEN_ATOL {int('atol' in chosen)}",
        f"#define FMU_CHOSEN_ATOL_V {int('atol_v' in chosen)}",
        f"#define FMU_SCENE_ORDER {int(s.max_order or 0)}",
        f"#define FMU_SCENE_ATOL_V {repr(float(s.atol_v or 0.0))}",
        f"#define FMU_MULTIPLIER_ATOL {repr(MULTIPLIER_ATOL)}",
        f"#define FMU_CORRECTION_ATOL_FACTOR {repr(CORRECTION_ATOL_FACTOR)}",
        f"#define FMU_DAMPING_SLOT {slots.get('damping', -1)}",
        f"#define FMU_PIVOT {int(pivot is not None)}",
        "static const double fmu_coef[3] = " + _c_doubles(coef) + ";",
        "static const int fmu_kind[FMU_N] = " + _c_ints(dae.kinds) + ";",
        "static const int fmu_alg[] = " + _c_ints(settings.algebraic) + ";",
        "static const int fmu_pos[] = " + _c_ints(settings.positions) + ";",
        "static const int fmu_vel[] = " + _c_ints(settings.velocities) + ";",
        "static const double fmu_e0[FMU_NE] = " + _c_doubles(e0) + ";",
        "static const double fmu_u0[FMU_NU] = " + _c_doubles(model.default_u()) + ";",
        "static const int fmu_input_slot[] = " + _c_ints([slots[n] for n in inputs]) + ";",
        "static const char *const fmu_element_names[] = {"
        + "".join(f"{_c_string(n)}, " for n in scene_schema.ELEMENTS) + "NULL};",
    ]
    if pivot is not None:
        acc = [-1 if a is None else a for a in pivot.acceleration]
        lines.append("static const int fmu_pivot[7] = " + _c_ints(
            [*pivot.position, *pivot.velocity, pivot.start, *acc]) + ";")
    lines += ["typedef struct { const char *name; int type, role, slot; double start; "
              "const char *start_text, *key; int rule; } FmuVariable;",
              "typedef struct { double lo; int lo_open; double hi; int hi_open; "
              "const char *message; } FmuRule;",
              "static const FmuVariable fmu_variables[FMU_NV] = {", *rows, "};",
              "static const FmuRule fmu_rules[FMU_NRULES] = {",
              *(rule_rows or ["  {0.0, 0, 0.0, 0, \"\"},"]), "};"]
    return "\n".join(lines) + "\n"


def _coefficients(settings) -> list[float]:
    """The one-step driver's coefficients (``ancf_onestep_create``'s ``coef``) as the engine's
    :class:`ancf_core.engine.onestep_compiled.CompiledOneStep` passes them; zeros for IDA."""
    if settings.integrator == "ida":
        return [0.0, 0.0, 0.0]
    from ancf_core.engine.onestep import coefficients

    return [float(c) for c in coefficients(settings.integrator, settings.rho_inf)]
