"""``examples/cosim_fmpy.py``: an fmpy master loop couples the beam FMU to a PD controller on its
root torque, which stops the pendulum's swing::

    pin  o=====================================o  tip     released from rest, horizontal
      ^  root_torque = -k (phi + pi/2) - c phi_dot         6 cable elements, E = 1e8 Pa
"""

import importlib.util
from pathlib import Path

import pytest

pytestmark = pytest.mark.fmu

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "cosim_fmpy.py"
# Largest tip speed in the last 0.5 s of 3 s, measured 2026-12-14: 0.39 m/s controlled, 5.96 m/s
# without the torque (Kelvin-Voigt damping does not damp the rigid swing). A factor 5 below
# the uncontrolled swing leaves ~3x room; a wrong sign of the torque makes it grow.
DECAY = 0.2
# The tip speed at t = 3 s: 0.35 m/s controlled, 2.63 m/s uncontrolled (ratio 0.13; the free
# swing's speed there depends on its phase, hence the looser bound).
FINAL_DECAY = 0.3
FIGURE_SIZE = 150_000  # bytes, as for the other examples' figures


@pytest.fixture(scope="module")
def numbers(tmp_path_factory):
    spec = importlib.util.spec_from_file_location("cosim_fmpy", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.main(show_plot=False, out_dir=tmp_path_factory.mktemp("cosim_fmpy"))


def test_controller_stops_the_swing(numbers):
    peak = numbers["peak_tip_speed_last"]
    assert peak["uncontrolled"] > 3.0  # m/s: the free pendulum is still swinging hard
    assert peak["controlled"] < DECAY * peak["uncontrolled"]
    final = numbers["final_tip_speed"]
    assert final["controlled"] < FINAL_DECAY * final["uncontrolled"]


def test_example_writes_a_small_figure(numbers):
    figure = Path(numbers["figure"])
    assert 0 < figure.stat().st_size < FIGURE_SIZE
