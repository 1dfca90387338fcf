"""speed.cap_twist: caps on |v| and |w|, direction kept, for any finite twist."""
import numpy as np
import pytest

from velkin_core.speed import cap_twist


def test_within_the_caps_unchanged():
    xi = np.array([0.1, 0.2, -0.1, 0.3, 0.0, 0.1])
    capped, s = cap_twist(xi, 0.5, 1.5)
    assert s == 1.0 and np.array_equal(capped, xi)


def test_the_tighter_cap_sets_the_factor():
    capped, s = cap_twist(np.array([0.3, 0.0, 0.4, 0.0, 0.0, 0.0]), 0.1, 0.2)
    assert s == pytest.approx(0.2)
    np.testing.assert_allclose(capped, [0.06, 0.0, 0.08, 0.0, 0.0, 0.0], rtol=1e-15)
    capped, s = cap_twist(np.array([0.0, 0.0, 0.1, 0.0, 0.5, 0.0]), 1.0, 0.2)
    assert s == pytest.approx(0.4) and capped[4] == pytest.approx(0.2) and capped[2] == pytest.approx(0.04)


@pytest.mark.parametrize("size", [1e6, 1e100, 1e200, 1e300, 1.7e308, np.finfo(float).max])
def test_huge_finite_twists_capped_with_direction_kept(size):
    rng = np.random.default_rng(3)
    for _ in range(50):
        direction = rng.uniform(-1, 1, 6)
        direction /= np.max(np.abs(direction))
        xi = direction * size
        assert np.all(np.isfinite(xi))
        capped, s = cap_twist(xi, 0.5, 1.5)
        assert np.all(np.isfinite(capped)) and 0.0 <= s < 1.0
        v, w = np.linalg.norm(capped[:3]), np.linalg.norm(capped[3:])
        assert v <= 0.5 * (1 + 1e-12) and w <= 1.5 * (1 + 1e-12)
        assert max(v / 0.5, w / 1.5) == pytest.approx(1.0, rel=1e-12)  # the tighter cap is reached, not zeroed
        np.testing.assert_allclose(capped / np.max(np.abs(capped)), direction, rtol=1e-12, atol=1e-15)


def test_zero_and_pure_parts():
    assert cap_twist(np.zeros(6), 0.5, 1.5)[1] == 1.0
    capped, s = cap_twist(np.array([0, 0, 0, 0, 0, -3.0]), 0.5, 1.5)
    assert s == pytest.approx(0.5) and capped[5] == pytest.approx(-1.5)
