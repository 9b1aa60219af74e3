"""The warning for an IDAS run that spent its steps failing the error test."""

from types import SimpleNamespace

from ancf_core.run.advice import FAILURE_CYCLE_SHARE, failure_cycle_advice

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


def test_every_solver_failure_names_a_scene_key_to_change():
    """A failure is told with its SUNDIALS name and what to change in the scene; IDA_BAD_T (an
    output time behind the integrator) is a bug of ours, not the scene's. The engine names the
    flag, the run room's advice adds the rest."""
    import re

    from ancf_core.engine.backends import IDA_FLAGS, flag_text
    from ancf_core.run.advice import FLAG_ADVICE, with_flag_advice

    keys = re.compile(r"\b(solver|beam|material|gravity|loads|joints)\b")
    for flag, name in IDA_FLAGS.items():
        assert flag_text(flag) == name  # data only: no advice in the engine
        if flag != -26:
            told = with_flag_advice(flag_text(flag))
            assert told.startswith(f"{name} (") and keys.search(told), (flag, told)
    assert set(FLAG_ADVICE) <= set(IDA_FLAGS.values())  # no advice for a flag nobody reports
    assert with_flag_advice("IDA_BAD_T") == "IDA_BAD_T"
    assert with_flag_advice("IDA flag -99") == "IDA flag -99"
