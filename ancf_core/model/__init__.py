"""The model of a scene: the CasADi system built from a scene, its runtime parameters and its output
expressions.

May import: casadi_models, ancf_core.scene.
"""
