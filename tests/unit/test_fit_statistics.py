"""Wald statistics of least-squares fits (``ancf_core.studies.fit_statistics``) on linear problems whose
exact answer is known, with columns that differ by eight decades in scale: E (Pa) next to a
damping time (s) in an identification gives Jacobian columns about that far apart."""

import numpy as np
import pytest
import scipy.stats

from ancf_core.studies.fit_statistics import (MOVE_FACTOR, RMS_FACTOR, implausibilities,
                                      wald_statistics)

SCALES = np.array([1e-4, 1e4])  # the columns' scales: eight decades apart
EXACT = 1e-10  # relative: both sides are O(1)-conditioned sums of 60 terms, rounding ~1e-14
SIGMA = 0.5  # the noise's standard deviation
N_FITS = 200
LEVEL = 0.95
# the number of 200 intervals holding the truth is binomial(200, 0.95): mean 190, standard
# deviation sqrt(200 * 0.95 * 0.05) = 3.08; 3 standard deviations either side (181..199)
# fail by chance with probability 0.003, while intervals of a wrong width fail it: width x0.73
# (the SI pseudo-inverse's damping) covers 84 %, 168 of 200
MARGIN = 3 * np.sqrt(N_FITS * LEVEL * (1 - LEVEL))


def _design(m=60, seed=0):
    """A well-conditioned (m, 2) design with correlated columns, and J: it column-scaled."""
    rng = np.random.default_rng(seed)
    x = rng.normal(size=m)
    X = np.column_stack([x, -0.7 * x + 0.7 * rng.normal(size=m)])
    return X, X * SCALES[None, :]


def test_the_covariance_is_exact_when_the_columns_differ_by_eight_decades():
    X, J = _design()
    r = np.random.default_rng(1).normal(size=len(J))
    s2 = r @ r / (len(J) - 2)
    # sigma^2 (J'J)^-1 = sigma^2 D^-1 (X'X)^-1 D^-1, X'X condition number about 10
    cov = s2 * np.linalg.inv(X.T @ X) / np.outer(SCALES, SCALES)
    se = np.sqrt(np.diag(cov))
    stats = wald_statistics(r, J, 0.95)
    assert stats.rank == 2 and stats.unidentifiable == ()
    assert stats.standard_errors == pytest.approx(se, rel=EXACT)
    assert stats.correlation[0, 1] == pytest.approx(cov[0, 1] / (se[0] * se[1]), rel=EXACT)
    assert 0.3 < abs(stats.correlation[0, 1]) < 0.9  # correlated, far from the +-1 of rounding
    t = scipy.stats.t.ppf(0.975, len(J) - 2)
    assert stats.half_widths == pytest.approx(t * se, rel=EXACT)


def test_95_percent_intervals_hold_the_truth_95_percent_of_the_time():
    X, J = _design(m=20)  # few degrees of freedom: the t quantile matters
    truth = np.array([3.0, -2.0]) / SCALES
    rng = np.random.default_rng(7)
    held = np.zeros(2, int)
    for _ in range(N_FITS):
        y = J @ truth + rng.normal(0.0, SIGMA, len(J))
        p = np.linalg.lstsq(X, y, rcond=None)[0] / SCALES  # solved where it is well-conditioned
        stats = wald_statistics(y - J @ p, J, LEVEL)
        held += np.abs(p - truth) <= stats.half_widths
    assert np.all(np.abs(held - LEVEL * N_FITS) <= MARGIN), held


def test_a_combination_the_data_do_not_determine_is_named():
    X, J = _design()
    rng = np.random.default_rng(2)
    third = rng.normal(size=len(J))
    # parameter 1 moves the residuals exactly as 1e8 times parameter 0 does
    J3 = np.column_stack([J[:, 0], 1e8 * J[:, 0], third])
    r = rng.normal(size=len(J))
    stats = wald_statistics(r, J3, 0.95, ["material.E", "material.damping", "gravity.g"],
                            [2e6, 0.015, 9.81])
    assert stats.rank == 2
    (text,) = stats.unidentifiable
    assert "dmaterial.E/material.E" in text and "dmaterial.damping/material.damping" in text
    assert "gravity.g" not in text
    assert np.all(np.isinf(stats.standard_errors[:2]))
    assert np.isnan(stats.correlation[0, 2]) and stats.correlation[2, 2] == pytest.approx(1.0)
    # g alone is determined: its standard error is the one of the fit without the redundant
    # column (the estimable part does not depend on how the other two share their effect)
    reduced = np.column_stack([J[:, 0], third])
    s2 = r @ r / (len(J) - 3)
    se_g = np.sqrt(s2 * np.linalg.inv(reduced.T @ reduced)[1, 1])
    assert stats.standard_errors[2] == pytest.approx(se_g, rel=1e-8)


def test_a_fit_to_data_in_the_wrong_units_is_implausible():
    columns, sigma = ("tip_x", "tip_y"), {"tip_x": 1e-3, "tip_y": 1e-3}
    keys, start = ("material.E",), {"material.E": 7e5}
    ok = implausibilities(columns, {"tip_x": 1.5e-3, "tip_y": 0.9e-3}, sigma, keys, start,
                          {"material.E": 7.7e5})
    assert ok == []
    # millimetres read as metres: the tip 1000 times too far, E driven towards 0
    bad = implausibilities(columns, {"tip_x": 1100.0, "tip_y": 0.9e-3}, sigma, keys, start,
                           {"material.E": 0.03})
    assert len(bad) == 2
    assert bad[0].startswith("column tip_x: residual rms 1.1e+03 is 1.1e+06 times its sigma")
    assert bad[1].startswith("material.E moved from its start 700000 to 0.03")
    edge = {"material.E": 7e5 / MOVE_FACTOR * 1.01}  # just inside: no warning
    assert implausibilities(columns, {c: RMS_FACTOR * 0.99e-3 for c in columns}, sigma, keys,
                            start, edge) == []
