"""One agent's turn: the heart of the simulator and of a deployed agent alike.

    Vehicle.read_state ──► stop rule ──► agent.step(k, measured, inbox) ──► stale-plan guard
        ──► hold or apply (Vehicle.apply | Vehicle.hold) ──► agent.applied(command)
        ──► plan record ──► outbox, row fields

:class:`AgentTurn` does all of it for one role; the simulator (``sim.ClosedLoop``) runs the two
turns over simulated vehicles and links, a deployed agent (``deploy.AgentRunner``) runs one
over its vehicle and the transport, adding only the clock, the wire, the handshake and its
log. Nothing here knows which of the two is calling.

One stop rule, decided when the vehicle is read, before the agent acts:

- a failed solve with no plan left held the vehicle at the previous turn ──► ``no_plan_hold``;
- the UAV's vehicle **reports** a touchdown (``Vehicle.touched_down``: a simulated plant in
  contact, its true height within ``landing_tolerance_m``; a MAVLink UAV's own fresh fix on
  the pad) **and** it is plausible: the height the vehicle reported at the previous turn was
  at most :data:`PLAUSIBLE_CLOSING_SPEED_MPS` · T_s above the tolerance (a height cannot fall
  from metres to the pad in one step; such a report is a glitch, noted in
  :attr:`Reading.note`, and the UAV flies on) ──► ``landed``.

Contact is the vehicle's to say, not the estimator's: a UAV whose filtered height reads a
few centimetres low is not on the pad, and a deployed UAV on a simulated vehicle now stops
where ``simulate`` does (it stopped on its estimate, the simulator on the truth).

One hold law (``plants.base.hold_acceleration``): when the agent's command has no plan behind
it (``StepOutput.no_plan``) it is never applied; the vehicle is told to hold and the row shows
the command it holds with.

Before step 0 the runner may feed the USV's deck predictor the samples its vehicle already
has (:meth:`AgentTurn.ingest_deck`, ``Vehicle.deck_backlog``), so that step 0 is a normal
step; the predictor sees them in the order the step-0 reading would have carried them.

Per-turn inputs from the estimators (a disturbance estimate θ, a deck forecast) arrive in
the measurement record the vehicle returns (:mod:`dmpc_codegen.measurement`), which
:class:`Reading` carries to the agent unchanged.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .agents.base import Agent, StepOutput
from .agents.deck import DECK_ROW_FIELDS, OwnDeck
from .agents.messages import message_step
from .config import Config
from .plans import PlanRecorder, own_plan
from .plants.base import hold_acceleration
from .record.columns import disturbance_fields
from .plants.vehicle import StopReason, Vehicle
from .roles import Role

__all__ = ["PLAUSIBLE_CLOSING_SPEED_MPS", "AgentTurn", "Reading", "StopReason", "TurnOutput"]

PLAUSIBLE_CLOSING_SPEED_MPS = 5.0
"""Fastest believable fall of the reported height (m/s). The UAV's vertical speed is limited
to 1 m/s and a deck heaves at a few m/s at most; a faster fall is a bad fix, not a landing."""


@dataclass
class Reading:
    """The start of a turn: what the vehicle reported, and whether the agent stops here."""

    step: int
    measured: object
    """The vehicle's measurement record, as the agent takes it (UAVMeasurement or x_b)."""
    stop: StopReason | None = None
    note: str | None = None
    """Something the stop rule refused to believe (an implausible touchdown), for the log."""


@dataclass
class TurnOutput:
    """What one turn did: the command the vehicle got, what to send, the row's fields."""

    step: int
    out: StepOutput
    command: np.ndarray
    """What the vehicle was told: the agent's command, or the one it holds with."""
    guarded: bool = False
    held: str | None = None
    """Why the vehicle was told to hold (None: the agent's command was applied)."""
    plan: tuple[int, np.ndarray] | None = None
    """(start step, points) of the plan the agent emitted this turn (plans.own_plan)."""
    fields: dict = field(default_factory=dict)
    """The row's command columns, ``guard`` (a guarded UAV) and ``no_plan`` (held)."""

    @property
    def outbox(self) -> list:
        return self.out.outbox


class AgentTurn:
    """One role's agent, its guard and its vehicle; :meth:`read` then :meth:`act` each step."""

    def __init__(self, role: Role | str, config: Config, agent: Agent, vehicle: Vehicle,
                 guard=None, plans: PlanRecorder | None = None):
        self.role, self.config = Role.parse(role), config
        self.agent, self.vehicle, self.guard, self.plans = agent, vehicle, guard, plans
        self.last_contact = 0
        """Newest step the peer was heard from (the guard's and the log's plan age)."""
        self.holds = 0
        self._last_height: float | None = None

    # ---------------------------------------------------------------- before step 0
    def ingest_deck(self, run_time: float | None, limit: int) -> int:
        """Feed the USV's deck predictor up to ``limit`` samples the vehicle already has
        (``Vehicle.deck_backlog``); how many it took (0: none left, or no predicted deck)."""
        deck = getattr(self.agent, "deck", None)
        if not isinstance(deck, OwnDeck) or not deck.on:
            return 0
        samples = self.vehicle.deck_backlog(run_time, limit)
        deck.ingest(samples)
        return len(samples)

    # ---------------------------------------------------------------- read and stop
    def read(self, step: int) -> Reading:
        """Read the vehicle at the start of ``step`` and apply the stop rule."""
        measured = self.vehicle.read_state(step)
        reading = Reading(step, measured)
        if self.holds:
            reading.stop = StopReason.NO_PLAN_HOLD
        elif self.role.lands:
            self._touchdown(reading, float(measured.x_v[0]))
        return reading

    def _touchdown(self, reading: Reading, height: float) -> None:
        previous, self._last_height = self._last_height, height
        if not self.vehicle.touched_down():
            return
        reach = self.config.landing_tolerance_m + PLAUSIBLE_CLOSING_SPEED_MPS * self.config.sample_time
        if previous is not None and previous <= reach:
            reading.stop = StopReason.LANDED
        else:
            before = "no reading" if previous is None else f"{previous:.3f} m"
            reading.note = (f"implausible touchdown at step {reading.step}: height {height:.3f} m "
                            f"after {before}; flying on")

    # ---------------------------------------------------------------- act
    def act(self, reading: Reading, inbox: list) -> TurnOutput:
        """Step the agent on the reading and ``inbox``, guard, hold or apply, record the plan."""
        k, measured = reading.step, reading.measured
        self.last_contact = max([self.last_contact] + [message_step(m) for m in inbox])
        out = self.agent.step(k, measured, inbox)
        guarded = False
        if self.guard is not None:
            out, guarded = self.guard(k, measured, out, self.last_contact)
        result = TurnOutput(k, out, out.command, guarded, plan=own_plan(out.outbox, out.info))
        if self.plans is not None:
            self.plans.record(self.role, k, result.plan)
        if out.no_plan:
            self._hold(result, measured)
        else:
            self.vehicle.apply(k, out.command)
        self.agent.applied(result.command)  # what the vehicle flies: the disturbance estimate's input
        result.fields = self.role.command_fields(result.command, out.attitude)
        result.fields.update(disturbance_fields(out.info))
        result.fields.update({k: out.info[k] for k in DECK_ROW_FIELDS if k in out.info})
        if self.guard is not None:
            result.fields["guard"] = int(guarded)
        if result.held:
            result.fields["no_plan"] = 1  # the agent's command was not applied: the vehicle holds
        return result

    def _hold(self, result: TurnOutput, measured) -> None:
        """No plan left: the vehicle holds instead of applying the fallback command."""
        result.held = f"solve failed at step {result.step} with no plan left"
        command = self.vehicle.hold(result.held)
        if command is None:  # an autopilot's own hold: the hold law on what it reported
            command = np.zeros(self.role.nu)
            velocity = self.role.exchanged_state(measured)[2:4]
            command[:2] = hold_acceleration(velocity, self.role.params(self.config).max_acceleration)
        result.command = np.asarray(command, dtype=float)
        self.holds += 1

    def close(self) -> None:
        self.agent.close()
