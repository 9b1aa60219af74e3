"""The stepping engine: solver options and the accuracy knob, the compiled-code cache, the IDA/CVODE
backends and their C driver, the stepper and the integration loop.

May import: casadi_models, ancf_core.scene, ancf_core.model.
"""
