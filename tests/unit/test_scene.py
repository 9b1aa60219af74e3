"""Scenes: the default pendulum, TOML round trips, the shipped scene files and the schema (every
validation message: test_scene_errors.py; the ``--set`` overrides: test_overrides.py)."""

from __future__ import annotations

import dataclasses
import math
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from ancf_core.scene import (
    InputSignal,
    BeamSpec, JointSpec, LoadSpec, OutputSpec, FmuSpec, Scene,
    default_scene, dump_scene, equivalent_rectangle, load_scene, load_scene_mapping, node_index,
    parse_scene, scene_to_mapping,
)
from ancf_core.engine.accuracy import (DEFAULT_ACCURACY, chosen_settings, fastest_frequency,
                                       settings_for)
from ancf_core.scene.schema import SCHEMA

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = sorted((ROOT / "examples" / "scenes").glob("*.toml"))

# A float computed twice the same way is bit-identical; 1e-12 leaves room for one rounding order.
EXACT = 1e-12
# 8.533e-7 is b h^3 / 12 = 8.5333...e-7 rounded to 4 digits: h moves by half that (~2e-5).
FOUR_DIGITS = 1e-4


# --- the default scene ---------------------------------------------------------------------------

def test_default_scene_is_the_papers_pendulum():
    s = default_scene()
    assert s.name == "pendulum"
    assert (s.beam.length, s.beam.width, s.beam.height) == (1.2, 0.02, 0.08)
    assert (s.beam.elements, s.beam.element, s.beam.angle, s.beam.origin) == (12, "shear", 0.0,
                                                                               (0.0, 0.0))
    assert (s.material.E, s.material.nu, s.material.rho) == (0.7e6, 0.3, 5540.0)
    assert (s.material.law, s.material.damping) == ("svk", 0.0)
    assert s.gravity.g == 9.81
    assert s.joints == (JointSpec("pin", "root"),)
    assert s.loads == ()
    assert (s.solver.t_end, s.solver.dt_out) == (1.0, 0.01)
    assert s.outputs.ry_norm_at == (0.4, 0.8)
    embedded = ROOT / "ancf_core" / "scene" / "scenes" / "pendulum.toml"
    assert s == load_scene(None) == load_scene(embedded)


def test_default_section_is_the_rectangle_of_the_errata():
    b = default_scene().beam
    assert b.width * b.height == pytest.approx(0.0016, rel=EXACT)
    assert b.width * b.height**3 / 12 == pytest.approx(8.533e-7, rel=FOUR_DIGITS)


def test_solver_defaults():
    s = default_scene().solver
    assert (s.accuracy, s.method, s.baumgarte) == (DEFAULT_ACCURACY, "index1", 0.0)
    assert (s.compiled, s.max_steps) == ("auto", 100000)
    # left to the engine's defaults or to the accuracy: unset in the scene
    assert (s.integrator, s.rho_inf, s.step) == (None, None, None)
    # the integrator and every tolerance of the default scene come from the accuracy: IDA, on
    # 12 shear elements whose fastest mode BDF-5 follows at 1e-5 m
    scene = default_scene()
    assert chosen_settings(scene) == {"integrator": "ida", **settings_for(
        DEFAULT_ACCURACY, scene.beam.length, fastest_frequency(scene.beam, scene.material))}


def test_scene_modules_do_not_import_casadi():
    code = "import sys, ancf_core.scene; assert 'casadi' not in sys.modules, 'casadi imported'"
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT)


def test_loading_a_scene_imports_no_room_above_the_scene():
    """The scene is data: reading and checking one needs neither the model nor the engine
    (the accuracy is resolved by the engine's options, the names are the scene's own)."""
    code = ("import sys, ancf_core.scene; ancf_core.scene.default_scene(); "
            "above = sorted(m for m in sys.modules if m.startswith('ancf_core.') and "
            "not m.startswith('ancf_core.scene')); assert not above, above")
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT)


def test_a_parsed_scene_is_checked_once(monkeypatch):
    """parse_scene checks the mapping and builds the scene from it without checking again; a
    scene built any other way is checked on construction (test_scene_errors.py)."""
    from ancf_core.scene import load, spec, validation

    calls = []

    def counted(*args, **kwargs):
        calls.append(1)
        return validation.check_mapping(*args, **kwargs)

    monkeypatch.setattr(load, "check_mapping", counted)
    monkeypatch.setattr(spec, "check_mapping", counted)
    parse_scene(load_scene_mapping(None), "pendulum")
    assert len(calls) == 1
    dataclasses.replace(default_scene(), description="again")
    assert len(calls) == 3  # default_scene parses once, replace checks the new scene once


def test_node_names():
    s = default_scene()
    assert [s.node_index(at) for at in ("root", "tip", 0, 7)] == [0, 12, 0, 7]
    assert node_index("tip", 6) == 6


# --- round trips ---------------------------------------------------------------------------------

def _with_everything() -> Scene:
    s = default_scene()
    return dataclasses.replace(
        s, description='quotes " and \\ and a tab\t and é',
        beam=dataclasses.replace(s.beam, angle=-0.3, origin=(0.1, -2.5e-3)),
        joints=(JointSpec("clamp", "root"), JointSpec("pin", 12)),
        loads=(LoadSpec("force", "tip", (1.5, -2.0)), LoadSpec("moment", 4, 0.25)),
        solver=dataclasses.replace(s.solver, compiled=False, method="ggl", baumgarte=10.0,
                                   integrator="generalized_alpha", rho_inf=0.8, step=1e-3),
        outputs=OutputSpec((0.45, 1.2), midspan_deflection=True),
        inputs=(InputSignal("root_torque", (0.0, 0.5), (1.0, -2.0)),),
    )


ROUND_TRIP = [default_scene, _with_everything, *(lambda p=p: load_scene(p) for p in EXAMPLES)]


@pytest.mark.parametrize("make", ROUND_TRIP)
def test_dump_then_load_gives_the_same_scene(make, tmp_path):
    scene = make()
    text = dump_scene(scene)
    assert parse_scene(tomllib.loads(text)) == scene
    (tmp_path / "s.toml").write_text(text)
    assert load_scene(tmp_path / "s.toml") == scene


@pytest.mark.parametrize("make", ROUND_TRIP)
def test_mapping_round_trip(make):
    scene = make()
    assert parse_scene(scene_to_mapping(scene)) == scene


def test_the_integrator_keys_are_written_only_when_set():
    """Left out, integrator, rho_inf and step are not written (TOML has no null; read back they
    are left out again); set, they are written and read back."""
    assert not {"integrator", "rho_inf", "step"} & set(scene_to_mapping(default_scene())["solver"])
    scene = load_scene(None, overrides=["solver.integrator=bathe", "solver.step=2.5e-3"])
    solver = tomllib.loads(dump_scene(scene))["solver"]
    assert (solver["integrator"], solver["step"]) == ("bathe", 2.5e-3) and "rho_inf" not in solver
    assert parse_scene(tomllib.loads(dump_scene(scene)), scene.name) == scene


def test_section_given_by_inertia_is_written_back_that_way():
    scene = load_scene(ROOT / "examples" / "scenes" / "pendulum_printed_inertia.toml")
    beam = tomllib.loads(dump_scene(scene))["beam"]
    assert (beam["area"], beam["second_moment"]) == (0.0016, 8.533e-6)
    assert "width" not in beam and "height" not in beam


def test_lists_become_tuples_so_scenes_compare_and_hash():
    s = default_scene()
    listed = dataclasses.replace(s, joints=[JointSpec("pin", "root")],
                                 outputs=OutputSpec([0.4, 0.8]))
    assert listed == s and hash(listed) == hash(s)
    assert LoadSpec("force", "tip", [0, 1]).value == (0, 1)


# --- the equivalent rectangle --------------------------------------------------------------------

def test_equivalent_rectangle_of_the_pendulum():
    b, h = equivalent_rectangle(0.0016, 0.02 * 0.08**3 / 12)
    assert b == pytest.approx(0.02, rel=EXACT) and h == pytest.approx(0.08, rel=EXACT)
    b, h = equivalent_rectangle(0.0016, 8.533e-7)  # the value rounded as the errata write it
    assert b == pytest.approx(0.02, rel=FOUR_DIGITS) and h == pytest.approx(0.08, rel=FOUR_DIGITS)


def test_area_and_second_moment_become_a_rectangle():
    def edit(m):
        del m["beam"]["width"], m["beam"]["height"]
        m["beam"].update(area=0.0016, second_moment=0.02 * 0.08**3 / 12)
    mapping = load_scene_mapping(None)
    edit(mapping)
    beam = parse_scene(mapping).beam
    assert beam.width == pytest.approx(0.02, rel=EXACT)
    assert beam.height == pytest.approx(0.08, rel=EXACT)
    assert (beam.area, beam.second_moment) == (0.0016, 0.02 * 0.08**3 / 12)


def test_printed_inertia_gives_a_thick_rectangle():
    beam = load_scene(ROOT / "examples" / "scenes" / "pendulum_printed_inertia.toml").beam
    assert beam.height == pytest.approx(math.sqrt(12 * 8.533e-6 / 0.0016), rel=EXACT)
    assert beam.height == pytest.approx(0.253, rel=1e-3)


# --- the shipped scene files ---------------------------------------------------------------------

def _flat(mapping: dict) -> dict:
    return {f"{t}.{k}": v for t, table in mapping.items() if isinstance(table, dict)
            for k, v in table.items()} | {t: v for t, v in mapping.items() if isinstance(v, list)}


VARIANTS = {  # what each pendulum variant changes in the default scene
    "pendulum_6el": {"beam.elements": 6},
    "pendulum_12el": {},
    "pendulum_g50": {"gravity.g": 50.0},
    "pendulum_g50_6el": {"gravity.g": 50.0, "beam.elements": 6},
    "pendulum_cable": {"beam.element": "cable", "outputs.ry_norm_at": []},
    "pendulum_cable_g50": {"beam.element": "cable", "outputs.ry_norm_at": [],
                           "gravity.g": 50.0},
    "pendulum_printed_inertia": {"beam.width": None, "beam.height": None, "beam.area": 0.0016,
                                 "beam.second_moment": 8.533e-6},
    "pendulum_paper_law": {"material.law": "paper"},
    "pendulum_steel": {"material.E": 2.1e11, "material.rho": 7850.0, "solver.max_order": 2,
                       "solver.atol_v": 1e-4, "solver.rtol": 1e-8, "solver.atol": 1e-10},
    "pendulum_96el": {"beam.elements": 96},
    "pendulum_root_torque": {"beam.elements": 6, "beam.element": "cable",
                             "outputs.ry_norm_at": [], "material.E": 1e8,
                             "material.damping": 1e-2, "solver.t_end": 3.0,
                             "fmu.inputs": ["root_torque"]},
    "pendulum_slender": {"beam.height": 0.0024, "material.E": 7.7778e8,
                         "material.law": "svk_split", "solver.max_order": 2,
                         "solver.atol_v": 1e-4, "solver.rtol": 1e-8, "solver.atol": 1e-10},
}


@pytest.mark.parametrize("path", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_every_example_scene_loads(path):
    scene = load_scene(path)
    assert scene.name == path.stem
    assert scene.description


@pytest.mark.parametrize("name", VARIANTS)
def test_pendulum_variants_change_only_what_their_name_says(name):
    default = _flat(scene_to_mapping(default_scene()))
    variant = _flat(scene_to_mapping(load_scene(ROOT / "examples" / "scenes" / f"{name}.toml")))
    changed = {k: variant.get(k) for k in default.keys() | variant.keys()
               if default.get(k) != variant.get(k) and not k.startswith("scene.")}
    assert changed == VARIANTS[name]


def test_cantilevers_are_clamped_and_loaded_at_the_tip():
    force = load_scene(ROOT / "examples" / "scenes" / "cantilever_tip_force.toml")
    moment = load_scene(ROOT / "examples" / "scenes" / "cantilever_tip_moment.toml")
    for s in (force, moment):
        assert s.joints == (JointSpec("clamp", "root"),) and s.gravity.g == 0.0
        EI = s.material.E * s.beam.width * s.beam.height**3 / 12
        assert EI == pytest.approx(175.0, rel=EXACT)
    assert force.loads == (LoadSpec("force", "tip", (0.0, -175.0)),)  # F L^2 / (E I) = 1
    assert moment.loads[0].value == pytest.approx(math.pi * 175.0 / 2, rel=EXACT)  # quarter arc


OTHER_SCENES = {"cantilever_tip_force", "cantilever_tip_moment", "slider_crank"}
OCP_SCENES = {"flexible_arm", "flexible_arm_cable"}  # examples/ocp_flexible_arm.py


def test_every_example_scene_is_in_the_examples_folder_list():
    shipped = {p.stem for p in EXAMPLES}
    assert shipped == set(VARIANTS) | OTHER_SCENES | OCP_SCENES


# --- the schema, the dataclasses and the documentation agree -------------------------------------

def test_schema_keys_are_the_dataclass_fields():
    from ancf_core.scene import GravitySpec, MaterialSpec, SolverSpec
    specs = {"beam": BeamSpec, "material": MaterialSpec, "gravity": GravitySpec,
             "joints": JointSpec, "loads": LoadSpec, "inputs": InputSignal, "solver": SolverSpec,
             "outputs": OutputSpec,
             "fmu": FmuSpec}
    for table, spec in specs.items():
        provenance = {"chosen"} if spec is SolverSpec else set()  # set by the scene, not a key
        assert set(SCHEMA[table]) == {f.name for f in dataclasses.fields(spec)} - provenance, \
            table
    assert set(SCHEMA) == set(specs) | {"scene"}


def test_docs_describe_every_key_and_every_shipped_scene():
    text = (ROOT / "docs" / "scenes.md").read_text(encoding="utf-8")
    for table, keys in SCHEMA.items():
        for key in keys:
            assert f"`{key}`" in text, f"{table}.{key} is not in docs/scenes.md"
    for path in EXAMPLES:
        assert path.name in text, f"{path.name} is not in docs/scenes.md"


def test_ancf_core_simulate_is_the_function_whatever_was_imported_before():
    """The function lives in ancf_core.run.simulation: ``ancf_core.simulate`` cannot turn into a
    module once a submodule of that name has been imported."""
    import ancf_core
    import ancf_core.run.simulation  # noqa: F401

    assert callable(ancf_core.simulate) and ancf_core.simulate.__name__ == "simulate"


def test_every_name_of_the_vocabulary_has_its_implementation():
    """Names are declared once (casadi_models.vocabulary); the registries implement exactly them."""
    from casadi_models import vocabulary
    from casadi_models.constraints import JOINTS
    from casadi_models.elements import ELEMENTS
    from ancf_core.model.build import SPECIAL_JOINTS

    assert tuple(ELEMENTS) == vocabulary.ELEMENT_NAMES
    assert {name: el.coords_per_node for name, el in ELEMENTS.items()} == vocabulary.COORDS_PER_NODE
    assert set(JOINTS) | set(SPECIAL_JOINTS) == set(vocabulary.JOINT_KINDS)


def test_every_law_has_its_facts():
    from casadi_models import vocabulary
    from casadi_models.material import LAW_FACTS

    assert tuple(LAW_FACTS) == vocabulary.LAWS
