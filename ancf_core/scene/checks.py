"""Checks across the tables of a scene mapping: nodes that exist and differ, joint keys by kind,
the crank's start, load values by kind, pivot inputs against the first joint, and the numbers
double precision can compute (:mod:`ancf_core.scene.scales`).

Called by :func:`ancf_core.scene.validation.check_mapping` after every key has been checked on
its own; like it, each check appends a message naming the key and the value to ``problems``.
"""

from __future__ import annotations

import math
from typing import Any

from casadi_models.vocabulary import COORDS_PER_NODE, node_index
from ancf_core.scene.messages import show_value, suggestion
from ancf_core.scene.names import PIVOT_INPUTS, ry_norm_name
from ancf_core.scene.schema import (CRANK_TOLERANCE, INTEGRATOR_DEFAULT, INTEGRATOR_KEYS,
                                   JOINT_KEYS, LOAD_KINDS, NODE_NAMES, SCHEMA)
from ancf_core.scene.scales import check_scales


OUTPUT_BYTES_MAX = 4e9
"""Largest result a run may hold (B): the output rows, each 8 bytes per coordinate, velocity
and output; t_end = 1e8 s at dt_out = 0.01 s once exhausted the memory without a word."""


def _check_output_size(clean: dict[str, Any], problems: list[str]) -> None:
    solver, beam = clean["solver"], clean["beam"]
    if not (solver.get("t_end") and solver.get("dt_out") and beam.get("elements")):
        return
    rows = solver["t_end"] / solver["dt_out"] + 1
    per_node = COORDS_PER_NODE.get(beam.get("element"), max(COORDS_PER_NODE.values()))
    columns = 2 * per_node * (beam["elements"] + 1) + 20
    size = 8 * rows * columns
    if size > OUTPUT_BYTES_MAX:
        problems.append(f"solver.t_end / solver.dt_out = {rows - 1:.3g} outputs of "
                        f"{columns} numbers: about {size / 1e9:.3g} GB of results, more than "
                        f"{OUTPUT_BYTES_MAX / 1e9:g} GB; raise solver.dt_out or shorten t_end")


def cross_checks(clean: dict[str, Any], problems: list[str]) -> None:
    """Append the problems that involve several keys or tables of a checked scene mapping."""
    solver, beam = clean["solver"], clean["beam"]
    if "dt_out" in solver and "t_end" in solver and solver["dt_out"] > solver["t_end"]:
        problems.append(f"solver.dt_out = {show_value(solver['dt_out'])}: must be <= "
                        f"solver.t_end = {show_value(solver['t_end'])}")
    if clean["outputs"].get("ry_norm_at") and beam.get("element") == "cable":
        problems.append(f"outputs.ry_norm_at = {show_value(clean['outputs']['ry_norm_at'])}"
                        ": the cable element has no transverse gradient r_y; ry_norm outputs "
                        "need beam.element = 'shear' or 'shear_locking_free'")
    elements = beam.get("elements")
    joints = [(f"joints[{i}].at", joint.get("at")) for i, joint in enumerate(clean["joints"])]
    _distinct_nodes(joints, elements, problems, "already has a joint")
    for i, joint in enumerate(clean["joints"]):
        _check_joint_keys(i, joint, beam, problems)
    _check_pivot_joint(clean, problems)
    _check_integrator_keys(solver, problems)
    _check_output_size(clean, problems)
    check_scales(clean, problems)
    _check_ry_points(clean["outputs"].get("ry_norm_at", ()), beam.get("length"), problems)
    _check_signals(clean, problems)
    for i, load in enumerate(clean["loads"]):
        _check_node(f"loads[{i}].at", load.get("at"), elements, problems)
        _check_load_value(i, load, problems)


def _check_integrator_keys(solver: dict[str, Any], problems: list[str]) -> None:
    """A key of :data:`INTEGRATOR_KEYS` only with an integrator that has it; a fixed step that
    reaches every output within ``solver.max_steps``."""
    integrator = solver.get("integrator")
    for key, owners in INTEGRATOR_KEYS.items():
        if key not in solver or (integrator or INTEGRATOR_DEFAULT) in owners:
            continue
        takes = " or ".join(show_value(o) for o in owners)
        # a misspelt integrator is left out of solver (and reported): not an owner either
        chosen = f"not solver.integrator = {show_value(integrator)}" if integrator else \
            f"and solver.integrator left out is {show_value(INTEGRATOR_DEFAULT)}"
        problems.append(f"solver.{key} = {show_value(solver[key])}: only solver.integrator = "
                        f"{takes} takes it, {chosen}")
    step, dt_out, max_steps = solver.get("step"), solver.get("dt_out"), solver.get("max_steps")
    if step and dt_out and max_steps and dt_out / step > max_steps:
        problems.append(f"solver.step = {show_value(step)}: {dt_out / step:.3g} steps per output "
                        f"interval solver.dt_out = {show_value(dt_out)}, more than "
                        f"solver.max_steps = {show_value(max_steps)}; raise the step (or "
                        "max_steps)")


def _check_signals(clean: dict[str, Any], problems: list[str]) -> None:
    """[[inputs]]: t and value of one length, t increasing from >= 0, one signal per input, none
    that the FMU also drives."""
    seen: dict[str, int] = {}
    fmu_inputs = clean["fmu"].get("inputs", ())
    for i, signal in enumerate(clean["inputs"]):
        t, value, name = signal.get("t"), signal.get("value"), signal.get("name")
        if t is not None and value is not None and len(t) != len(value):
            problems.append(f"inputs[{i}].value = {show_value(value)}: {len(value)} values for "
                            f"{len(t)} times in inputs[{i}].t")
        if t is not None and (not t or t[0] < 0 or any(b <= a for a, b in zip(t, t[1:]))):
            problems.append(f"inputs[{i}].t = {show_value(t)}: must be increasing from >= 0 s "
                            f"(at least one time)")
        if name in seen:
            problems.append(f"inputs[{i}].name = {show_value(name)}: already driven by "
                            f"inputs[{seen[name]}]")
        if name in fmu_inputs:
            problems.append(f"inputs[{i}].name = {show_value(name)}: also an FMU input "
                            f"(fmu.inputs); an input is a signal or the FMU's, not both")
        if name is not None:
            seen.setdefault(name, i)


def _check_ry_points(points: tuple[float, ...], length: float | None,
                     problems: list[str]) -> None:
    """Stretch outputs lie on the beam (0 <= x <= length) and have distinct column names."""
    seen: dict[str, str] = {}
    for j, x in enumerate(points):
        key = f"outputs.ry_norm_at[{j}]"
        if length is not None and not 0.0 <= x <= length:
            problems.append(f"{key} = {show_value(x)}: must lie on the beam, in [0, "
                            f"beam.length = {show_value(length)}] m")
        name = ry_norm_name(x)
        if name in seen:
            problems.append(f"{key} = {show_value(x)}: column {name} is already listed "
                            f"({seen[name]})")
        seen.setdefault(name, key)


def _distinct_nodes(keyed: list[tuple[str, Any]], elements: int | None, problems: list[str],
                    taken: str) -> None:
    """Check nodes that must exist and differ (joints, outputs): two at one node are an error."""
    seen: dict[int, str] = {}
    for key, at in keyed:
        index = _check_node(key, at, elements, problems)
        if index in seen:
            problems.append(f"{key} = {show_value(at)}: node {index} {taken} ({seen[index]})")
        elif index is not None:
            seen[index] = key


def _check_node(key: str, at: Any, elements: int | None, problems: list[str]) -> int | None:
    """Report a node that does not exist; return its index when it does (and the mesh is known)."""
    if at is None:
        return None
    if isinstance(at, str) and at not in NODE_NAMES:
        problems.append(f"{key} = {show_value(at)}: unknown node name; valid names: 'root', "
                        f"'tip' or an index{suggestion(at, NODE_NAMES)}")
        return None
    if elements is None:
        return None
    try:
        return node_index(at, elements)
    except ValueError:
        problems.append(f"{key} = {show_value(at)}: node does not exist (the mesh has nodes "
                        f"0..{elements}, 'root', 'tip')")
        return None


def _check_load_value(i: int, load: dict[str, Any], problems: list[str]) -> None:
    kind, value = load.get("kind"), load.get("value")
    if value is None or kind not in LOAD_KINDS:
        return
    if kind == "force" and not isinstance(value, tuple):
        problems.append(f"loads[{i}].value = {show_value(value)}: a force needs [Fx, Fy] (N)")
        del load["value"]
    elif kind == "moment" and isinstance(value, tuple):
        problems.append(f"loads[{i}].value = {show_value(value)}: a moment needs one number M "
                        "(N m, counter-clockwise positive)")
        del load["value"]


def _check_joint_keys(i: int, joint: dict[str, Any], beam: dict[str, Any],
                      problems: list[str]) -> None:
    """A joint has exactly the keys of its kind; a crank's tip starts at its node."""
    kind = joint.get("kind")
    if kind not in JOINT_KEYS:
        return
    for key in JOINT_KEYS[kind]:
        if key not in joint:
            unit = SCHEMA["joints"][key].unit
            problems.append(f"missing required key 'joints[{i}].{key}' ({unit}) for "
                            f"joints[{i}].kind = {show_value(kind)}")
    for key in set(SCHEMA["joints"]) - {"kind", "at"} - set(JOINT_KEYS[kind]):
        if key in joint:
            owners = [k for k, keys in JOINT_KEYS.items() if key in keys]
            problems.append(f"joints[{i}].{key} = {show_value(joint[key])}: only a "
                            f"{' or '.join(owners)} has '{key}' (joints[{i}].kind = "
                            f"{show_value(kind)})")
            del joint[key]
    if kind == "crank" and {"center", "length"} <= joint.keys():
        _check_crank_start(i, joint, beam, problems)


def _check_crank_start(i: int, joint: dict[str, Any], beam: dict[str, Any],
                       problems: list[str]) -> None:
    """Runs start from the reference configuration: the crank tip must be at the node then."""
    elements, length = beam.get("elements"), beam.get("length")
    at = joint.get("at")
    if elements is None or length is None or at is None:
        return
    index = {"root": 0, "tip": elements}.get(at, at)
    if not isinstance(index, int) or not 0 <= index <= elements:
        return
    s = length * index / elements
    angle, origin = beam.get("angle", 0.0), beam.get("origin", (0.0, 0.0))
    node = (origin[0] + s * math.cos(angle), origin[1] + s * math.sin(angle))
    center = joint["center"]
    distance = math.hypot(node[0] - center[0], node[1] - center[1])
    if not math.isclose(distance, joint["length"], rel_tol=CRANK_TOLERANCE):
        problems.append(
            f"joints[{i}].length = {show_value(joint['length'])}: node {index} starts at "
            f"({node[0]:.9g}, {node[1]:.9g}) m, {distance:.9g} m from joints[{i}].center = "
            f"{show_value(list(center))}; the crank tip must start at the node (set the length "
            f"to {distance:.9g} or move the centre)")


def _check_pivot_joint(clean: dict[str, Any], problems: list[str]) -> None:
    """The pivot inputs move the ground point of the first joint, so it must be a pin or clamp."""
    inputs = clean["fmu"].get("inputs", ())
    first = clean["joints"][0].get("kind") if clean["joints"] else None
    if any(n in PIVOT_INPUTS for n in inputs) and not clean["joints"]:
        problems.append(f"fmu.inputs = {show_value(list(inputs))}: the pivot inputs move the "
                        "ground point of joints[0], and the scene has no joint; add a pin or a "
                        "clamp")
    if first in ("crank", "slider") and any(n in PIVOT_INPUTS for n in inputs):
        problems.append(f"fmu.inputs = {show_value(list(inputs))}: the pivot inputs move the "
                        f"ground point of joints[0], a {show_value(first)}; make joints[0] a "
                        "pin or a clamp")
