"""Runs and their products: simulate, results, output folders, advice, the accuracy check, statics,
plots, how a command ends.

May import: casadi_models, ancf_core.scene, ancf_core.model, ancf_core.engine.
"""
