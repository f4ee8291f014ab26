import numpy as np
import pytest

from dmpc_codegen.config import config_from_dict, load_config
from dmpc_codegen.models import uav_horizontal, uav_vertical, usv

# DESIGN.md / the paper's reference implementation, at T_s = 0.05 s.
PAPER = {
    "h": (np.array([[1, 0, .0499, 0], [0, 1, 0, .0499], [0, 0, .9950, 0], [0, 0, 0, .9950]]),
          np.array([[.0012, 0], [0, .0012], [.0499, 0], [0, .0499]])),
    "v": (np.array([[1, .0470], [0, .8825]]), np.array([[.0030], [.1175]])),
    "b": (np.diag([1, 1, .9753, .9753]) + np.diag([.0494, .0494], 2),
          np.array([[.0012, 0], [0, .0012], [.0494, 0], [0, .0494]])),
}


@pytest.mark.parametrize("build,key", [(uav_horizontal, "h"), (uav_vertical, "v"), (usv, "b")])
def test_discretization_matches_paper(build, key):
    model = build(load_config("configs/paper.yaml"))
    A, B = PAPER[key]
    np.testing.assert_allclose(model.A.round(4), A, atol=1e-12)
    np.testing.assert_allclose(model.B.round(4), B, atol=1e-12)


def test_zoh_is_exact_for_constant_input():
    """Integrating the ODE finely over one period gives the ZOH step."""
    config = config_from_dict({"sample_time": 0.2})
    model = uav_vertical(config)
    x, u = np.array([3.0, -0.5]), np.array([0.7])
    fine = x.copy()
    steps = 20000
    for _ in range(steps):
        fine = fine + (config.sample_time / steps) * np.array(model.ode(fine, u)).ravel()
    np.testing.assert_allclose(model.step(x, u), fine, atol=1e-4)
