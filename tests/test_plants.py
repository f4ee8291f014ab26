"""The plants: one sample period of the paper's linear models, true state owned, copies out."""

import numpy as np
import scipy.linalg

from dmpc_codegen.agents import UAVMeasurement
from dmpc_codegen.config import load_config
from dmpc_codegen.plants import Plant, UAVPlant, USVPlant, USVState

CONFIG = load_config("configs/scenarios/nominal.yaml")


def zoh(a_c, b_c, ts):
    """Exact zero-order hold, computed here independently of models.py."""
    n, m = b_c.shape
    block = np.zeros((n + m, n + m))
    block[:n, :n], block[:n, n:] = a_c, b_c
    phi = scipy.linalg.expm(block * ts)
    return phi[:n, :n], phi[:n, n:]


def planar(drag):
    a_c = np.zeros((4, 4))
    a_c[0, 2] = a_c[1, 3] = 1.0
    a_c[2, 2], a_c[3, 3] = -drag[0], -drag[1]
    return a_c, np.vstack([np.zeros((2, 2)), np.eye(2)])


def test_uav_plant_steps_the_paper_models_over_one_sample_period():
    plant = UAVPlant(CONFIG)
    assert isinstance(plant, Plant)
    x_h, x_v = CONFIG.initial.x_h(), CONFIG.initial.x_v()
    command = np.array([1.0, -2.0, -0.5])
    plant.step(command)
    A_h, B_h = zoh(*planar(CONFIG.uav.drag), CONFIG.sample_time)
    tau, k_w = CONFIG.uav.vertical.tau_w, CONFIG.uav.vertical.k_w
    A_v, B_v = zoh(np.array([[0.0, 1.0], [0.0, -1 / tau]]), np.array([[0.0], [k_w / tau]]),
                   CONFIG.sample_time)
    assert np.allclose(plant.state.x_h, A_h @ x_h + B_h @ command[:2], atol=1e-12)
    assert np.allclose(plant.state.x_v, A_v @ x_v + B_v @ command[2:], atol=1e-12)
    assert plant.steps == 1
    measured = plant.measure()
    assert isinstance(measured, UAVMeasurement) and np.array_equal(measured.x_h, plant.state.x_h)


def test_usv_plant_owns_its_state():
    start = USVState(np.array([5.0, 1.0, 0.5, 0.0]))
    plant = USVPlant(CONFIG, start, steps=7)
    assert isinstance(plant, Plant) and plant.steps == 7
    plant.state.x_b[0] = 99.0  # a copy: the plant is not changed through it
    plant.measure().x_b[1] = 99.0
    start.x_b[2] = 99.0
    assert np.array_equal(plant.state.x_b, [5.0, 1.0, 0.5, 0.0])
    A_b, B_b = zoh(*planar(CONFIG.usv.drag), CONFIG.sample_time)
    plant.step(np.array([0.3, -0.3]))
    assert np.allclose(plant.measure().x_b, A_b @ [5.0, 1.0, 0.5, 0.0] + B_b @ [0.3, -0.3], atol=1e-12)
