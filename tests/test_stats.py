"""Weighted quantiles (cargen_fe.stats): known answers and the midpoint rule."""

from __future__ import annotations

import numpy as np
import pytest

from cargen_fe.stats import weighted_quantile


def test_equal_weights_midpoint_rule():
    x = np.array([4.0, 1.0, 3.0, 2.0])
    w = np.ones(4)
    # sorted values sit at 1/8, 3/8, 5/8, 7/8
    assert weighted_quantile(x, w, 0.5) == pytest.approx(2.5)
    assert weighted_quantile(x, w, [0.125, 0.875]) == pytest.approx([1.0, 4.0])
    assert weighted_quantile(x, w, [0.0, 1.0]) == pytest.approx([1.0, 4.0])  # clamped


def test_a_heavy_value_pulls_the_quantile():
    x = np.array([1.0, 2.0, 3.0, 4.0])
    w = np.array([1.0, 1.0, 1.0, 5.0])
    # 4 sits at (8 - 2.5) / 8 = 0.6875, 3 at 2.5 / 8 = 0.3125
    assert weighted_quantile(x, w, 0.5) == pytest.approx(3.5)
    assert float(np.median(x)) == 2.5


def test_many_small_cold_elements_do_not_hide_a_hot_tenth():
    cold = np.ones(900)
    x = np.r_[cold, 10.0]
    w = np.r_[np.full(900, 0.1), 10.0]  # 90 % of the volume cold in 900 pieces, 10 % hot
    assert weighted_quantile(x, w, 0.95) == pytest.approx(10.0)
    coarse = weighted_quantile(np.r_[np.ones(9), 10.0], np.full(10, 10.0), 0.95)
    assert coarse == pytest.approx(10.0)


@pytest.mark.parametrize("x, w", [(np.zeros(0), np.zeros(0)), (np.ones(3), np.ones(2)),
                                  (np.ones(2), np.array([1.0, -1.0])), (np.ones(2), np.zeros(2))])
def test_bad_input_is_refused(x, w):
    with pytest.raises(ValueError, match="weighted_quantile"):
        weighted_quantile(x, w, 0.5)
