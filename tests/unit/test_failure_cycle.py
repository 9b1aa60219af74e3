"""The warning for an IDAS run that spent its steps failing the error test."""

from types import SimpleNamespace

from ancf_core.integrate import FAILURE_CYCLE_SHARE, failure_cycle_advice

SOLVER = SimpleNamespace(atol=1e-7, atol_v=0.0)


def test_a_failure_cycle_is_reported_with_the_setting_to_change():
    # the 6-element steel cantilever under its tip moment, atol_v = atol, t in [0, 0.05] s
    advice = failure_cycle_advice({"nsteps": 2166, "netfails": 1471}, SOLVER)
    assert "1471 of 2166 steps (68 %)" in advice and "solver.atol_v" in advice
    # with a velocity tolerance already set the advice is another
    loose = SimpleNamespace(atol=1e-7, atol_v=1e-5)
    assert "tighten rtol" in failure_cycle_advice({"nsteps": 2166, "netfails": 1471}, loose)


def test_healthy_and_short_runs_pass_silently():
    # the default pendulum (1 failure in 1969 steps), a shipped cantilever (4 %), and a run too
    # short for a share to mean anything
    for stats in ({"nsteps": 1969, "netfails": 1}, {"nsteps": 2951, "netfails": 123},
                  {"nsteps": 40, "netfails": 30}):
        assert failure_cycle_advice(stats, SOLVER) is None
    at_threshold = {"nsteps": 1000, "netfails": int(FAILURE_CYCLE_SHARE * 1000)}
    assert failure_cycle_advice(at_threshold, SOLVER) is None
