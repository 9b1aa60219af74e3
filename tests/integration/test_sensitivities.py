"""Exact sensitivities (``simulate(..., sensitivities=[...])``, ``ancf run --sensitivity``)
against central differences of plain runs.

The paper's pendulum, coarse and short, damped, with a tip force::

    pin  o=====================================o  tip     released from rest, horizontal
       root (0, 0)          L = 1.2 m          | F = (0, -2) N     4 shear elements, 0.3 s
"""

import json

import numpy as np
import pytest

from ancf_core.model import build as model_module
from ancf_core.cli import main
from ancf_core.engine.integrate import IntegrationError
from ancf_core.scene.messages import SceneError
from ancf_core.model.parameters import parameter_table
from ancf_core.scene import load_scene
from ancf_core.simulation import simulate
from ancf_core.studies.parameter_keys import column_name, parameter_values, sensitivity_keys
from ancf_core.studies.sensitivities import SensitivityError, SensitivityModel
from ancf_core.engine.options import SolverOptions

BASE = ["beam.elements=4", "solver.t_end=0.3", "solver.compiled=false",
        "loads=[{kind='force', at='tip', value=[0.0, -2.0]}]"]
KEYS = ["material.E", "gravity.g", "material.damping", "loads[0].value[1]"]
# The sensitivities at rtol 1e-8 against central differences of plain runs at rtol 1e-10 with
# a relative step of 1e-4: the differences' truncation (h^2 f'''/6) and rounding (integration
# error / h, about 1e-10 x 10 / 1e-4) are each about 1e-5 of a column's largest value, and so
# is the sensitivity's own error at rtol 1e-8. Measured: at most 1.2e-5 (d/d damping), 2.4e-6
# (d/dE), 3e-7 (d/dg) over every output column. A missing direct term (E in the strain energy,
# g in the reactions) or a wrong scale is off by O(1).
RELATIVE_STEP = 1e-4
CD_TOLERANCES = ["solver.rtol=1e-10", "solver.atol=1e-12"]
SENSITIVITY_TOLERANCES = ["solver.rtol=1e-8", "solver.atol=1e-10"]
AGREEMENT = 1e-4  # of each column's largest absolute value
# An output that vanishes identically (a pin's constraint residual, exact for any
# parameter: 1e-26 to 1e-24 m here) has rounding for both its sensitivity and its differences
# (1.2e-20 against 2e-22 with one order of the unknowns, below 1e-20 with another): its column
# is skipped when the output itself stays below this in its units; every output that moves is
# above 1e-3 here
ZERO = 1e-15


def _central_difference(overrides, key, value, output_names):
    step = RELATIVE_STEP * (value if value else 1.0)
    runs = [simulate(load_scene(None, overrides=[*overrides, *CD_TOLERANCES,
                                                 f"{key}={float(value + sign * step)!r}"]),
                     progress=False) for sign in (1, -1)]
    return {name: (runs[0][name] - runs[1][name]) / (2 * step) for name in output_names}


def _worst(results, key, reference):
    """Largest deviation of the sensitivity columns of ``key`` from ``reference``, relative to
    each column's largest absolute value; the column of an output that vanishes identically
    (:data:`ZERO`) counts as 0."""
    worst = 0.0
    for name, cd in reference.items():
        S = results[column_name(name, key)]
        scale = np.abs(cd).max()
        if np.abs(results[name]).max() < ZERO:
            continue
        worst = max(worst, np.abs(S - cd).max() / scale)
    return worst


@pytest.fixture(scope="module")
def damped():
    overrides = [*BASE, "material.damping=0.01"]
    scene = load_scene(None, overrides=[*overrides, *SENSITIVITY_TOLERANCES])
    return overrides, scene, simulate(scene, progress=False, sensitivities=KEYS)


@pytest.mark.parametrize("key", KEYS)
def test_sensitivities_match_central_differences(damped, key):
    overrides, scene, results = damped
    value = parameter_values(scene, [key])[0]
    reference = _central_difference(overrides, key, value, results.names[1:14])
    assert _worst(results, key, reference) < AGREEMENT


@pytest.mark.parametrize("method", ["ggl", "eliminate"])
def test_every_dae_form_gives_the_same_sensitivities(damped, method):
    """The sensitivities are integrated on the run's own form: GGL and the eliminated ODE agree
    with the index-1 form's within AGREEMENT (measured against differences: 2e-5 and 3e-7 of
    a column). The constraint residual is left out: 0 in the eliminated form, noise in GGL."""
    overrides, scene, results = damped
    other = load_scene(None, overrides=[*overrides, *SENSITIVITY_TOLERANCES,
                                        f"solver.method={method}"])
    theirs = simulate(other, progress=False, sensitivities=["material.E"])
    reference = {n: results[column_name(n, "material.E")] for n in results.names[1:14]
                 if n != "constraint_residual"}
    assert _worst(theirs, "material.E", reference) < AGREEMENT


def test_the_outputs_are_those_of_the_plain_run(damped):
    _, scene, results = damped
    plain = simulate(scene, progress=False)
    for name in plain.names:
        np.testing.assert_array_equal(results[name], plain[name])
    assert results.units[column_name("tip_x", "material.E")] == "m/Pa"
    assert results.units[column_name("pin_fy", "loads[0].value[1]")] == "N/N"
    assert results.stats["sensitivities"]["keys"] == KEYS


def test_damping_is_a_parameter_when_asked_even_at_zero():
    """An undamped scene has no damping term nor parameter; d/d damping at 0 is still defined
    (the damping enters linearly): against a one-sided second-order difference, which needs no
    negative damping."""
    overrides = [*BASE, "solver.t_end=0.2"]
    scene = load_scene(None, overrides=[*overrides, *SENSITIVITY_TOLERANCES])
    assert "material.damping" not in [p.key for p in parameter_table(scene, ())]
    assert "material.damping" in sensitivity_keys(scene)
    results = simulate(scene, progress=False, sensitivities=["material.damping"])
    # the damping acts on the fast cross-section modes, so the motion is far from linear in
    # it near 0: at h = 1e-5 s the difference's truncation was 2e-3 of a column, at 1e-6 s
    # 1.1e-5 (and rounding 1.7e-4 at 1e-7 s; measured)
    h = 1e-6  # s
    runs = [simulate(load_scene(None, overrides=[*overrides, *CD_TOLERANCES,
                                                 f"material.damping={k * h!r}"]), progress=False)
            for k in (0, 1, 2)]
    names = results.names[1:14]
    reference = {n: (-3 * runs[0][n] + 4 * runs[1][n] - runs[2][n]) / (2 * h) for n in names}
    assert _worst(results, "material.damping", reference) < AGREEMENT
    assert np.abs(results[column_name("tip_y", "material.damping")]).max() > 0


def test_an_unknown_key_is_refused_before_any_model_is_built(monkeypatch):
    def no_model(*args, **kwargs):
        raise AssertionError("a model was built")

    monkeypatch.setattr(model_module, "build_model", no_model)
    scene = load_scene(None, overrides=BASE)
    with pytest.raises(SceneError) as err:
        simulate(scene, progress=False, sensitivities=["material.e", "beam.length"])
    text = str(err.value)
    assert "'material.e'" in text and "did you mean 'material.E'" in text
    assert "'beam.length'" in text and "loads[0].value[1]" in text  # the valid keys are listed


def test_a_failed_sensitivity_integration_reports_the_time_reached():
    scene = load_scene(None, overrides=[*BASE, "solver.t_end=0.05"])
    plain = simulate(scene, progress=False)
    # 3 steps per output interval cannot start IDAS from rest at these tolerances
    sm = SensitivityModel(scene, ["material.E"], SolverOptions.of(scene, max_steps=3))
    with pytest.raises(SensitivityError, match=r"failed after t = 0 s of 0.05 s") as err:
        sm.evaluate(plain["time"], plain.e, plain.v)
    assert err.value.t_reached == 0.0
    assert np.isnan(err.value.partial.values[1:]).all()


def test_the_cli_writes_the_columns_and_refuses_a_bad_key(tmp_path, capsys):
    out = tmp_path / "run"
    short = ["--set", "beam.elements=4", "--set", "solver.t_end=0.02", "--set",
             "solver.compiled=false", "--set", "outputs.ry_norm_at=[]"]
    assert main(["run", "--sensitivity", "material.E", "--no-plots", "--out", str(out),
                 *short]) == 0
    header = (out / "results.csv").read_text().splitlines()[0].split(",")
    assert "d_tip_x__d_material.E" in header and "d_energy_total__d_material.E" in header
    info = json.loads((out / "run.json").read_text())
    assert info["units"]["d_tip_x__d_material.E"] == "m/Pa"
    bad = tmp_path / "bad"
    assert main(["run", "--sensitivity", "material.EE", "--out", str(bad), *short]) == 2
    assert "--sensitivity 'material.EE'" in capsys.readouterr().err
    assert not bad.exists()  # nothing was written


def test_the_primal_failure_keeps_its_time(tmp_path):
    """A run that stops early still raises with its own time reached; the sensitivity columns
    cover the outputs it computed."""
    scene = load_scene(None, overrides=[*BASE, "solver.t_end=0.05", "solver.max_steps=3"])
    with pytest.raises(IntegrationError) as err:
        simulate(scene, progress=False, sensitivities=["material.E"])
    assert err.value.t_reached < 0.05
    assert column_name("tip_x", "material.E") in err.value.results.names


@pytest.mark.parametrize("integrator", ["bathe", "generalized_alpha"])
def test_sensitivities_with_a_one_step_integrator_are_refused_before_the_build(integrator):
    """The sensitivities are IDAS's: a scene asking for a one-step integrator is told so rather
    than integrated silently with another method."""
    from ancf_core.scene.messages import SceneError
    from ancf_core.studies.parameter_keys import check_keys

    scene = load_scene(None, overrides=[f"solver.integrator='{integrator}'", "solver.step=5e-4"])
    with pytest.raises(SceneError, match=rf"solver.integrator = '{integrator}'.*IDAS"):
        check_keys(scene, ["material.E"])
