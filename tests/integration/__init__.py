"""Integration tests: whole simulations against analytic limits, each other and the command line.

This file makes ``tests/integration`` a package so that its module names
(``integration.test_energy`` ...) cannot collide with same-named test modules in the other test
folders.
"""
