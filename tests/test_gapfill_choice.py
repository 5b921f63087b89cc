"""How ``auto`` scores the methods on its test gaps: the mean log error ratio to each test's best, one
test counting at most ``AUTO_CAP``."""

from __future__ import annotations

import numpy as np
import pytest

from mocapflow.analysis import gapfill


def test_a_method_best_on_every_test_scores_zero_and_the_others_their_mean_log_ratio():
    tests = [{"pca": 1.0, "spline": 2.0}, {"pca": 3.0, "spline": 3.0 * np.e}]
    scores = gapfill._scores(tests, ["pca", "spline"])
    assert scores == pytest.approx({"pca": 0.0, "spline": (np.log(2.0) + 1.0) / 2})


def test_one_failed_test_counts_at_most_the_cap():
    """pca is best on 7 tests of 8 and fails on one (a million times the best error); the spline is
    twice the best everywhere: capped, pca's one failure does not make the spline look better."""
    tests = [{"pca": 1.0, "spline": 2.0}] * 7 + [{"pca": 1e6, "spline": 1.0}]
    scores = gapfill._scores(tests, ["pca", "spline"])
    assert scores["pca"] == pytest.approx(gapfill.AUTO_CAP / 8)
    assert scores["spline"] == pytest.approx(7 * np.log(2.0) / 8)
    assert scores["pca"] < scores["spline"]
    uncapped = np.log(1e6) / 8
    assert uncapped > scores["spline"]  # what the mean alone would have said


def test_an_exact_fill_on_one_test_counts_at_most_the_cap_against_the_others():
    tests = [{"pattern": 0.0, "pca": 0.5}, {"pattern": 2.0, "pca": 1.0}]
    scores = gapfill._scores(tests, ["pattern", "pca"])
    assert scores == pytest.approx({"pattern": np.log(2.0) / 2, "pca": gapfill.AUTO_CAP / 2})


def test_methods_that_could_not_fill_a_test_are_scored_on_the_others():
    tests = [{"pca": 1.0}, {"pca": 2.0, "rigid": 1.0}, {}]
    assert gapfill._scores(tests, ["pca", "rigid"]) == pytest.approx({"pca": np.log(2.0) / 2, "rigid": 0.0})
