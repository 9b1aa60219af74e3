"""The FMI 2.0 co-simulation FMU of an ancf-beam scene (pythonfmu), and fmpy helpers.

Imports ancf_core; nothing in the package imports fmu (the ``ancf fmu`` command loads it lazily).
"""
