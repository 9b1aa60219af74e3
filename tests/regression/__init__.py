"""Regression tests: stored results of the paper's pendulum (tests/regression/data).

This file makes ``tests/regression`` a package so that its module names cannot collide with
same-named test modules in the other test folders.
"""
