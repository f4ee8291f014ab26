import casadi as ca
import numpy as np
import pytest

from dmpc_codegen.config import SafetyParams
from dmpc_codegen.safety import landing_allowed, min_height, safety_margin

S = SafetyParams(h_s=4.0, d_s=2.0, d_l=1.0)


@pytest.mark.parametrize("d,expected", [
    (5.0, 4.0), (2.0, 4.0),          # d ≥ d_s ⇒ h ≥ h_s
    (1.5, 2.0), (1.0, 0.0), (1.75, 3.0),  # d_l ≤ d < d_s ⇒ linear ramp
    (0.5, 0.0), (0.0, 0.0),          # d < d_l ⇒ h ≥ 0
])
def test_three_cases(d, expected):
    assert min_height(d, S) == pytest.approx(expected)


def test_symbolic_matches_numeric():
    d = ca.SX.sym("d")
    f = ca.Function("h_min", [d], [min_height(d, S)])
    for value in np.linspace(-1, 6, 57):
        assert float(f(value)) == pytest.approx(float(min_height(value, S)))


def test_margin_sign_and_gate():
    assert safety_margin(3.0, 5.0, S) == pytest.approx(-1.0)
    assert safety_margin(0.1, 0.5, S) == pytest.approx(0.1)
    np.testing.assert_array_equal(landing_allowed(np.array([1.9, 2.0, 3.0]), S), [1, 0, 0])
