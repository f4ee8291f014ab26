"""The agent turn's one stop rule and one hold law, against a scripted vehicle."""

from __future__ import annotations

import numpy as np
import pytest

from dmpc_codegen.agents.base import StepOutput
from dmpc_codegen.config import config_from_dict
from dmpc_codegen.measurement import UAVMeasurement
from dmpc_codegen.plants import StopReason
from dmpc_codegen.plants.base import hold_acceleration
from dmpc_codegen.turn import PLAUSIBLE_CLOSING_SPEED_MPS, AgentTurn

CONFIG = config_from_dict({"horizon": 10})


class ScriptedVehicle:
    """Reports the given heights, one per step, and a touchdown where its height is within the
    tolerance (``contact``: its own say instead); records what it is told."""

    def __init__(self, heights, velocity=(0.8, -0.4), hold_command=None, contact=None):
        self.heights, self.velocity = list(heights), np.array(velocity)
        self.applied, self.held, self.hold_command = [], None, hold_command
        self.contact, self.step = contact, None

    def read_state(self, step):
        self.step = step
        return UAVMeasurement(np.array([1.0, 2.0, *self.velocity]),
                              np.array([self.heights[step], -0.2]))

    def touched_down(self):
        if self.contact is not None:
            return self.contact[self.step]
        return self.heights[self.step] <= CONFIG.landing_tolerance_m

    def apply(self, step, command):
        self.applied.append((step, np.array(command)))

    def hold(self, reason):
        self.held = reason
        return self.hold_command


class FixedAgent:
    def __init__(self, no_plan=False):
        self.no_plan = no_plan

    def step(self, k, measured, inbox):
        return StepOutput(np.array([0.5, 0.5, -0.3]), [], (0.01, 0.02), no_plan=self.no_plan)

    def applied(self, command):
        self.flown = np.array(command)

    def close(self):
        pass


def _stops(heights, contact=None) -> list:
    turn = AgentTurn("uav", CONFIG, FixedAgent(), ScriptedVehicle(heights, contact=contact))
    return [turn.read(k) for k in range(len(heights))]


def test_the_uav_stops_when_its_vehicle_reports_touchdown_from_close_above():
    tol = CONFIG.landing_tolerance_m
    readings = _stops([0.3, 0.2, tol + 0.01, tol])
    assert [r.stop for r in readings] == [None, None, None, StopReason.LANDED]


def test_contact_is_the_vehicles_to_say_not_the_measured_height():
    # A filtered height that reads low (2 cm) while the plant is not in contact: fly on;
    # contact reported with the estimate still 6 cm up: landed.
    readings = _stops([0.3, 0.02, 0.06], contact=[False, False, True])
    assert [r.stop for r in readings] == [None, None, StopReason.LANDED]


def test_a_height_that_falls_from_metres_to_zero_in_one_step_is_no_touchdown():
    readings = _stops([4.0, 0.0, 0.01])
    assert readings[1].stop is None and "implausible touchdown" in readings[1].note
    # The next reading, close to the last, is believed: the UAV has landed.
    assert readings[2].stop is StopReason.LANDED


def test_the_plausible_fall_per_step_is_the_closing_speed_times_the_sample_time():
    tol, reach = CONFIG.landing_tolerance_m, PLAUSIBLE_CLOSING_SPEED_MPS * CONFIG.sample_time
    assert _stops([tol + reach * 0.99, 0.0])[1].stop is StopReason.LANDED
    assert _stops([tol + reach * 1.01, 0.0])[1].stop is None


def test_the_usv_never_stops_on_a_height():
    vehicle = ScriptedVehicle([0.0, 0.0])
    vehicle.read_state = lambda step: np.array([0.0, 0.0, 1.0, 0.0])
    turn = AgentTurn("usv", CONFIG, FixedAgent(), vehicle)
    assert turn.read(0).stop is None and turn.read(1).stop is None


@pytest.mark.parametrize("vehicle_knows", [True, False])
def test_a_command_without_a_plan_is_never_applied_the_vehicle_holds_and_the_next_turn_stops(
        vehicle_knows):
    known = np.array([-0.1, 0.2, 0.0])
    vehicle = ScriptedVehicle([5.0, 5.0], hold_command=known if vehicle_knows else None)
    turn = AgentTurn("uav", CONFIG, FixedAgent(no_plan=True), vehicle)
    out = turn.act(turn.read(0), [])
    assert vehicle.applied == [] and vehicle.held == out.held
    assert out.fields["no_plan"] == 1 and turn.holds == 1
    # The row shows the command the vehicle holds with: its own, else the hold law a = −k v
    # on the velocity it reported (w_cmd 0: keep the altitude).
    limit = CONFIG.uav.max_acceleration
    expected = known if vehicle_knows else [*hold_acceleration(vehicle.velocity, limit), 0.0]
    assert [out.fields[n] for n in ("a_x", "a_y", "w_cmd")] == pytest.approx(expected)
    assert turn.agent.flown == pytest.approx(expected)  # the agent's estimator learns the hold
    assert turn.read(1).stop is StopReason.NO_PLAN_HOLD


def test_a_planned_command_is_applied_and_shown():
    vehicle = ScriptedVehicle([5.0])
    turn = AgentTurn("uav", CONFIG, FixedAgent(), vehicle)
    out = turn.act(turn.read(0), [])
    assert out.held is None and "no_plan" not in out.fields
    assert vehicle.applied[0][0] == 0 and list(vehicle.applied[0][1]) == [0.5, 0.5, -0.3]
    assert (out.fields["a_x"], out.fields["roll"], out.fields["pitch"]) == (0.5, 0.01, 0.02)
