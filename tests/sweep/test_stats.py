import math

from toolkit.sweep.stats import bootstrap_median, wilson


def test_wilson_known_values():
    p, lo, hi = wilson(5, 10)
    assert p == 0.5 and math.isclose(lo, 0.2366, abs_tol=1e-4) and math.isclose(hi, 0.7634, abs_tol=1e-4)
    p, lo, hi = wilson(0, 4)
    assert p == 0 and lo == 0 and math.isclose(hi, 0.4899, abs_tol=1e-4)
    p, lo, hi = wilson(20, 20)
    assert hi == 1.0 and math.isclose(lo, 0.8389, abs_tol=1e-4)
    assert math.isnan(wilson(0, 0)[0])


def test_bootstrap_median_is_seeded_and_brackets_the_median():
    x = [0.4, 0.5, 0.55, 0.6, 0.7, 0.9, 1.3]
    a = bootstrap_median(x)
    assert a == bootstrap_median(x)
    med, lo, hi = a
    assert med == 0.6 and lo <= med <= hi and lo >= 0.4 and hi <= 1.3 and lo < hi
    assert bootstrap_median([2.0]) == (2.0, 2.0, 2.0)
    assert all(math.isnan(v) for v in bootstrap_median([None, float("nan")]))
