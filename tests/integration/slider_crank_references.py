"""Closed forms of the flexible slider-crank (``examples/scenes/slider_crank.toml``).

The crank's start-up, the rigid kinematics and the quasi-static mid-span deflection. numpy only,
written independently of :mod:`casadi_models.constraints`, so that
``tests/integration/test_slider_crank.py`` and ``benchmarks/slider_crank.py`` (which imports this
module as ``tests.integration.slider_crank_references``) compare the simulation with formulas, not
with the code under test::

    centre o--a--A====== l ======B  slider on the line y = y_centre
"""

import numpy as np


def crank_motion(t, speed: float, ramp_time: float, theta0: float = 0.0):
    """(theta (rad), omega (rad/s), alpha (rad/s^2)) of the (1 - cos) start-up at times t (s)."""
    t = np.asarray(t, float)
    T = ramp_time
    x = np.pi * np.minimum(t, T) / T
    ramping = t < T
    theta = np.where(ramping, 0.5 * speed * (t - T / np.pi * np.sin(x)), speed * (t - 0.5 * T))
    omega = np.where(ramping, 0.5 * speed * (1 - np.cos(x)), speed)
    alpha = np.where(ramping, 0.5 * speed * np.pi / T * np.sin(x), 0.0)
    return theta0 + theta, omega, alpha


def rigid_slider_crank(t, a: float, l: float, speed: float, ramp_time: float):
    """Rigid kinematics at times t (s): crank tip A, slider B (m) and their accelerations (m/s^2).

    x_B = a cos(theta) + sqrt(l^2 - a^2 sin^2(theta)) from the centre, along the slider line;
    the accelerations differentiate it twice through theta(t). Returns a dict of (N, 2) arrays
    ``A``, ``B``, ``acc_A``, ``acc_B`` relative to the crank centre.
    """
    th, w, al = crank_motion(t, speed, ramp_time)
    s, c = np.sin(th), np.cos(th)
    D = np.sqrt(l**2 - a**2 * s**2)
    x = a * c + D
    x_th = -a * s - a**2 * s * c / D
    x_thth = -a * c - a**2 * (c**2 - s**2) / D - a**4 * s**2 * c**2 / D**3
    zero = np.zeros_like(x)
    return {
        "A": a * np.column_stack([c, s]),
        "B": np.column_stack([x, zero]),
        "acc_A": a * np.column_stack([-al * s - w**2 * c, al * c - w**2 * s]),
        "acc_B": np.column_stack([x_thth * w**2 + x_th * al, zero]),
    }


def quasi_static_midspan(t, a: float, l: float, speed: float, ramp_time: float,
                         E: float, I: float, rho_A: float):
    """Mid-span deflection (m) of a simply supported Euler-Bernoulli rod under its rigid inertia.

    In rigid plane motion the acceleration varies linearly along the rod, so the d'Alembert load
    across it, f(x) = -rho A a(x) . n, is linear; the antisymmetric part of a linear load bends a
    simply supported beam antisymmetrically, so only its mean acts at mid-span:
    w = 5 f_mean l^4 / (384 E I), f_mean = -rho A (a_A + a_B) . n / 2, n the chord's left normal.
    Left out: the axial force (|N| up to 8 % of the Euler load here), the rod's own vibration
    (first frequency 8.5 crank speeds: ~1.4 % amplification) and shear (~0.15 %).
    """
    k = rigid_slider_crank(t, a, l, speed, ramp_time)
    u = (k["B"] - k["A"]) / l
    n = np.column_stack([-u[:, 1], u[:, 0]])
    f_mean = -rho_A * 0.5 * np.sum((k["acc_A"] + k["acc_B"]) * n, axis=1)
    return 5 * f_mean * l**4 / (384 * E * I)
