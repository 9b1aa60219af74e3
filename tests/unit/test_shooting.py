"""The multiple-shooting interval map (:mod:`ancf_core.control.shooting`, issue 32 item 2).

::

     tau = 2 N m over h = 0.02 s
      ->  o=====o=====o     the cable arm, 2 elements, from rest (polar coordinates)
         pin

The map is CVODES on the polar ODE; checked against the project's own integrator over the
same interval (the Stepper on the same model, mapped to polar by ``m.state``), its Jacobian
in u against central differences of the map, and its refusals.
"""

from __future__ import annotations

import numpy as np
import pytest

from ancf_core.control.shooting import shooting_integrator
from ancf_core.engine.options import SolverOptions
from ancf_core.engine.stepper import Stepper
from ancf_core.ocp import ocp_model

H, TAU = 0.02, 2.0  # s, N m


def test_one_interval_is_the_projects_integration_in_polar_coordinates(cable_arm_polar, cable_arm):
    """Positions (lengths over l, angles) and rates after h from rest under a held torque."""
    phi = shooting_integrator(cable_arm_polar, H)
    x0 = np.asarray(cable_arm_polar.x_rest, float).ravel()
    xf = np.array(phi(x0=x0, u=TAU)["xf"]).ravel()
    stepper = Stepper(cable_arm_polar.model, SolverOptions.of(cable_arm, integrator="ida"))
    stepper.step(H, [TAU])
    e, v = stepper.coordinates()
    x_ref = np.array(cable_arm_polar.state(e, v)).ravel()
    nq = len(x0) // 2
    # both integrators at about 1e-6 of the state: the arm turns by 0.2 rad and its rates
    # reach ~20 m/s, so 1e-5 rad and 1e-4 m/s are ten times their tolerances
    np.testing.assert_allclose(xf[:nq], x_ref[:nq], atol=1e-5)
    np.testing.assert_allclose(xf[nq:], x_ref[nq:], atol=1e-4)
    assert np.abs(xf[nq:]).max() > 0.1  # it moved


def test_the_torque_sensitivity_is_the_maps_derivative(cable_arm_polar):
    """d xf / d u by CVODES' staggered sensitivities at the default tolerances against a
    central difference of the map at reltol 1e-10 (step 1e-3 N m: truncation ~1e-6 of the
    derivative, integration noise ~1e-10 x 20 m/s / 2e-3 N m = 1e-6; at the default reltol
    1e-6 the noise alone would be 1e-2, measured 1.8 % off)."""
    x0 = np.asarray(cable_arm_polar.x_rest, float).ravel()
    jac = shooting_integrator(cable_arm_polar, H).factory("dxf_du", ["x0", "u"], ["jac:xf:u"])
    d = np.array(jac(x0, TAU)).ravel()
    tight = shooting_integrator(cable_arm_polar, H, reltol=1e-10, abstol=1e-12)
    du = 1e-3
    fd = (np.array(tight(x0=x0, u=TAU + du)["xf"]).ravel()
          - np.array(tight(x0=x0, u=TAU - du)["xf"]).ravel()) / (2 * du)
    # measured 1.1e-5 of the largest entry, 1e-4 of each: the sensitivities carry the
    # integrator's own error (1e-6 asked, grown over 0.02 s); 1e-3 leaves 10x, and a wrong
    # derivative (a missing term) would be O(1) off
    np.testing.assert_allclose(d, fd, rtol=1e-3, atol=1e-3 * np.abs(fd).max())


def test_refusals_name_what_is_wrong(cable_arm, cable_arm_polar):
    implicit = ocp_model(cable_arm, coordinates="polar", form="implicit")
    with pytest.raises(ValueError, match="explicit"):
        shooting_integrator(implicit, H)
    with pytest.raises(ValueError, match="h=0.0"):
        shooting_integrator(cable_arm_polar, 0.0)
    with pytest.raises(ValueError, match="material.E"):
        shooting_integrator(ocp_model(cable_arm, parameters=("material.E",)), H)
