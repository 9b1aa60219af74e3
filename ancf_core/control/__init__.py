"""Optimal control: the OCP model, the rest-to-rest slew, its torques and the collocation grid.

May import: every room below (casadi_models, scene, model, engine, run), not ancf_core.studies.
"""
