"""Studies made of many runs: sensitivities, identification, sweeps.

May import: every room below (casadi_models, scene, model, engine, run), not ancf_core.control.
"""
