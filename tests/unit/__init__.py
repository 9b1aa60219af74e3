"""Unit tests: formula-level checks of casadi_models (elements, assembly, loads, energies).

This file makes ``tests/unit`` a package so that its module names (``unit.test_energy`` ...) cannot
collide with same-named test modules in the other test folders.
"""
