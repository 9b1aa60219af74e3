"""Public entry point ``ancf_core.simulation.simulate`` (README, "From Python"): the function
lives in the run room, :mod:`ancf_core.run.simulation`; this path stays for users' scripts."""

from ancf_core.run.simulation import simulate  # noqa: F401
