"""Identification (``ancf_core.studies.identify``, ``ancf identify``) on a small, fast case: the
paper's pendulum, 4 shear elements, 0.3 s, its tip measured every 10 ms::

    pin  o=====================================o  tip (x, y) measured
       root (0, 0)          L = 1.2 m

The "measurement" is the project's own run at known values; the fit starts from the scene's.
With noise, the intervals are tested on examples/identify_pendulum.py (tests/test_examples.py).
"""

import json

import numpy as np
import pytest

from ancf_core.model import build as model_module
from ancf_core.cli import main
from ancf_core.studies.identify import identify, read_measurements
from ancf_core.scene.messages import SceneError
from ancf_core.run.results import structured, write_csv
from ancf_core.scene import load_scene
from ancf_core.run.simulation import simulate

SMALL = ["beam.elements=4", "solver.t_end=0.3", "solver.compiled=false",
         # damped: the cross-section modes are stiff, their velocities held to 100 atol
         "solver.atol_v=1e-5"]
TRUE = {"material.E": 0.77e6, "material.damping": 0.01}
# Noise-free data from the same model and options: the fit's only error is the optimiser's
# stopping test (scipy's xtol 1e-8 on the scaled variables), not the integration's
NOISE_FREE = 1e-6


def _measured(noise=0.0, seed=3, columns=("tip_x", "tip_y"), values=TRUE):
    truth = load_scene(None, overrides=[*SMALL, *(f"{k}={v!r}" for k, v in values.items())])
    run = simulate(truth, progress=False)
    rng = np.random.default_rng(seed)
    t = run["time"][1:]
    return structured(["time", *columns],
                      [t, *(run[c][1:] + rng.normal(0.0, noise, t.size) if noise else run[c][1:]
                            for c in columns)])


def test_noise_free_data_give_back_the_values_it_was_made_with():
    """From E = 0.7 MPa and no damping (where the scene has no damping term at all) to the
    values of the run that made the data."""
    scene = load_scene(None, overrides=SMALL)
    assert scene.material.damping == 0.0
    result = identify(scene, _measured(), fit=list(TRUE))
    assert result.converged
    for k, v in TRUE.items():
        assert result.estimates[k] == pytest.approx(v, rel=NOISE_FREE)
        assert result.start[k] == (0.7e6 if k == "material.E" else 0.0)
    assert result.residual_norm < 1e-8  # m: the data are the model's own outputs


def test_bad_input_is_told_before_any_model_is_built(monkeypatch):
    def no_model(*args, **kwargs):
        raise AssertionError("a model was built")

    monkeypatch.setattr(model_module, "build_model", no_model)
    scene = load_scene(None, overrides=SMALL)
    data = structured(["time", "tip_z"], [np.array([0.1, 0.05]), np.array([1.0, 2.0])])
    with pytest.raises(SceneError) as err:
        identify(scene, data, fit=["material.E"])
    text = str(err.value)
    assert "'tip_z'" in text and "tip_x" in text  # names the column, lists the outputs
    assert "increasing" in text
    with pytest.raises(SceneError, match=r"fit 'material.nu'.*valid keys are material.E"):
        identify(scene, _measured_stub(), fit=["material.nu"])
    with pytest.raises(SceneError, match=r"sigma 'tip_x' = -1.0: must be > 0"):
        identify(scene, _measured_stub(), fit=["material.E"], sigma={"tip_x": -1.0})


def _measured_stub():
    t = np.linspace(0.01, 0.1, 10)
    return structured(["time", "tip_x"], [t, np.ones_like(t)])


def test_the_cli_writes_estimates_intervals_and_the_fitted_trajectory(tmp_path, capsys):
    data = _measured(columns=("tip_y",), values={"material.E": 0.75e6})
    path = tmp_path / "measured.csv"
    write_csv(path, data)
    assert read_measurements(path).dtype.names == ("time", "tip_y")
    out = tmp_path / "fit"
    args = ["identify", "--data", str(path), "--fit", "material.E", "--out", str(out)]
    assert main([*args, *(x for s in SMALL for x in ("--set", s))]) == 0
    info = json.loads((out / "identification.json").read_text())
    E = info["parameters"]["material.E"]
    assert E["estimate"] == pytest.approx(0.75e6, rel=NOISE_FREE) and E["unit"] == "Pa"
    assert E["interval"][0] <= E["estimate"] <= E["interval"][1]
    assert info["converged"] is True
    header = (out / "fitted.csv").read_text().splitlines()[0]
    assert header == "time,tip_y_measured,tip_y_fitted,tip_y_residual"
    assert load_scene(out / "scene.toml").material.E == pytest.approx(E["estimate"])
    assert "material.E = " in capsys.readouterr().out
    bad = tmp_path / "bad"
    assert main(["identify", "--data", str(path), "--fit", "material.EE", "--out", str(bad),
                 *(x for s in SMALL for x in ("--set", s))]) == 2
    assert "did you mean 'material.E'" in capsys.readouterr().err
    assert not bad.exists()


def test_a_measured_file_is_read_with_comments_and_refused_with_its_name(tmp_path):
    good = tmp_path / "good.csv"
    good.write_text("# measured at the lab\ntime,tip_y\n0.01,-0.1\n# a note\n0.02,-0.2\n")
    data = read_measurements(good, load_scene(None, overrides=SMALL))
    assert data["tip_y"].tolist() == [-0.1, -0.2]
    bad = tmp_path / "bad.csv"
    bad.write_text("time,tip_y\n0.01,abc\n")
    with pytest.raises(ValueError, match=r"--data .*bad.csv: not a number"):
        read_measurements(bad)
    with pytest.raises(ValueError, match=r"--data .*missing.csv: cannot be read"):
        read_measurements(tmp_path / "missing.csv")


def test_max_runs_below_one_is_refused_before_any_model_is_built(monkeypatch):
    def no_model(*args, **kwargs):
        raise AssertionError("a model was built")

    monkeypatch.setattr(model_module, "build_model", no_model)
    scene = load_scene(None, overrides=SMALL)
    for bad in (0, -3):
        with pytest.raises(ValueError, match=rf"max_runs = {bad}: must be an integer >= 1"):
            identify(scene, _measured_stub(), fit=["material.E"], max_runs=bad)


@pytest.mark.expected_warning("the implausible-fit warning is what this test checks")
def test_a_tip_in_millimetres_fitted_as_metres_is_a_warning(tmp_path, caplog):
    """The data 1000 times the model's tip: whatever E the fit reaches, the residual is far
    above the 1 m default sigma; the warning is logged and kept in identification.json."""
    from ancf_core.studies.identify import write_identification

    data = _measured(columns=("tip_y",))
    data["tip_y"] *= 1000.0  # mm
    scene = load_scene(None, overrides=SMALL)
    with caplog.at_level("WARNING", logger="ancf_core"):
        result = identify(scene, data, fit=["material.E"], max_runs=3)
    assert any(w.startswith("column tip_y: residual rms") for w in result.warnings)
    assert any("column tip_y: residual rms" in r.getMessage() for r in caplog.records
               if r.name.startswith("ancf_core") and r.levelname == "WARNING")
    write_identification(result, tmp_path)
    info = json.loads((tmp_path / "identification.json").read_text())
    assert info["warnings"] == list(result.warnings)


def test_a_plausible_fit_has_no_warnings():
    scene = load_scene(None, overrides=SMALL)
    result = identify(scene, _measured(columns=("tip_y",), values={"material.E": 0.75e6}),
                      fit=["material.E"], sigma={"tip_y": 1e-3})
    assert result.converged and result.warnings == ()
