"""Timing the touchdown on a moving deck (``landing.deck: predicted``), on the UAV.

Problem (2) measures the height to the predicted pad, so its touchdown row (with the predicted
deck the landing profile :func:`~dmpc_codegen.problems.deck.touchdown_row`) already limits the
closing speed at contact — if the forecast is right. What remains is when to go: the UAV holds
the decision height h_dec above the heaving pad (θ ``floor``, raised where the forecast pad
rises faster than the UAV climbs) until the USV's forecast shows a window at the predicted
contact — the pad tilt there (plus ``tilt_band_sigmas`` bands), the forecast's closing-speed
error, and a descent the UAV can follow within its own speed bounds (opt-in
``saturated_descent``: over a deck falling too fast for that, the slower descent it can fly,
tested at its later contact) — while it is settled at
h_dec well inside the landing disc; then it commits (floor 0). Each step it re-checks the mean
tilt at the contact predicted from its current height; beyond ``go_around_tilt_deg`` (by
default the late limit), or out of the disc, and still above ``abort_below_m``, it climbs
back to h_dec: a go-around. Opt-in, the commit needs the UAV within ``commit_distance_m``
of the pad, and a committed UAV carried beyond ``go_around_distance_m`` above
``abort_below_m`` goes around or holds its height (``off_centre``). Waiting is bounded:
after ``max_wait_s`` over the pad the wider ``late_*`` limits apply. Without a fresh, converged
forecast it never goes below h_dec.
Committed, ``touchdown_push_m`` has the problems aim that far below the predicted pad, so a
height estimate a few centimetres off does not hold the UAV hovering over the deck
(:meth:`TouchdownTiming._pushed`).

Contact time: the descent the touchdown row allows, ḣ = −(k_l h − w_min_land), reaches the
landing tolerance h_t after t_c = ln((h + c) / (h_t + c)) / k_l with c = −w_min_land / k_l
(t_c = (h − h_t) / −w_min_land when k_l = 0).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from ..config import Config
from ..problems.deck import touchdown_row
from ..safety import planned_min_height

FORECAST_MAX_AGE_S = 1.0
"""A forecast older than this (its entry 0 this long ago) is not used to commit."""
DRIFT_ALLOWANCE_M = 0.25
"""A waiting UAV keeps h_min of its current distance plus this above the pad: the planned
distances assume it stays over the pad, and a gust can carry it out of the landing disc
(measured: 1.1 → 1.5 m in 3 s at a ~10 m/s gusting wind, holding 0.5 m: 62 violation
steps). A UAV commits only this far inside the landing disc (d ≤ d_l − this): a descent
takes ~1.5 s, and one committed at d = 0.94 m was carried out to 1.25 m at 0.3 m (30
violation steps, −0.58 m)."""
CLIMB_SHARE = 0.8
"""The share of its w_max a waiting UAV is assumed to climb at (its vertical lag)."""
ACCEL_SPAN_S = 0.2
"""The predicted pad acceleration at the contact: the speed's central difference over ± this
(the regression predictor's lead spacing)."""
SETTLED_M = 0.25
"""The UAV commits only within this of h_dec (it has reached the decision height)."""
RATE_SPAN_S = 0.1
"""``landing.distance_lead_s``: the distance's rate is its change over this span."""


def contact_time(h: float, config: Config) -> float:
    """t_c (s): the descent the touchdown row allows from height ``h`` to contact (the true
    height within ``landing_tolerance_m``: where a touchdown is recorded)."""
    k_l, w_min_land = touchdown_row(config)
    h, tolerance = max(float(h), config.landing_tolerance_m), config.landing_tolerance_m
    if k_l == 0:
        return (h - tolerance) / -w_min_land
    return float(np.log((h - w_min_land / k_l) / (tolerance - w_min_land / k_l)) / k_l)


def descent_rates(h: float, config: Config, times: np.ndarray) -> np.ndarray:
    """ḣ (m/s, ≤ 0) of the descent the touchdown row allows from height ``h``, at ``times``
    (s) after it starts: ḣ = −(k_l·h(t) − w_min_land), so h(t) + c = (h + c)·e^{−k_l t} with
    c = −w_min_land / k_l."""
    k_l, w_min_land = touchdown_row(config)
    if k_l == 0:
        return np.full(len(times), w_min_land)
    return -(k_l * max(float(h), 0.0) - w_min_land) * np.exp(-k_l * np.asarray(times))


@dataclass
class TimingCounters:
    go_arounds: int = 0
    wait_steps: int = 0
    """Steps spent over the pad (d < d_l) without having committed."""
    commits: int = 0


class TouchdownTiming:
    """θ ``pad``, ``pad_margin`` and ``floor`` of the vertical problems, step by step."""

    def __init__(self, config: Config, lag_steps: int = 0, period_steps: int = 1):
        self.config, self.landing = config, config.landing
        self.lag_steps = lag_steps
        """Steps from a commit until the UAV's descent can begin (the cascade: its outer
        reference, planned with the old floor, is replaced only 2c steps later)."""
        self.period_steps = period_steps
        """Steps between the forecasts the UAV receives (the cascade's USV sends every c
        steps)."""
        self.committed_at: int | None = None
        self.committed = False
        self.counters = TimingCounters()
        self._usable_at: int | None = None
        """The step of the last :meth:`update` if the forecast was usable then."""
        self._floor = self.landing.decision_height_m
        """The floor of the last decision: h_dec (and its drift) waiting, 0 or the held height
        committed."""
        self._step: int | None = None
        """The step of the last :meth:`update` (:meth:`_pushed`)."""
        self.pushing = False
        """Committed and its measured height has been within the landing tolerance since the
        commit or the end of a hold: the push acts (:meth:`_pushed`)."""
        self._held: float | None = None
        """The height a committed UAV holds off the centre (``off_centre: hold``), or None."""
        self._recent: deque[float] = deque(
            maxlen=max(int(round(RATE_SPAN_S / config.sample_time)), 1) + 1)
        """The current distances of the last steps (``distance_lead_s``)."""
        self._centre_steps = 0
        """Steps over the pad waiting or holding (``centre_wait_s``)."""

    def theta(self, step: int, h: float, d_now: float, forecast, length: int) -> dict:
        """The deck θ fields over ``length`` entries from ``step``; ``forecast`` may be None."""
        self.update(step, h, d_now, forecast)
        return self.fields(step, forecast, length)

    def update(self, step: int, h: float, d_now: float, forecast) -> None:
        """This step's decision: commit, go around, or keep waiting (once per step)."""
        usable = self._usable(step, forecast)
        over_pad = d_now < self.config.safety.d_l
        self.counters.wait_steps += int(over_pad and not self.committed)
        self._centre_steps += int(over_pad and (not self.committed or self._held is not None))
        window = usable and over_pad and self._window(step, h, forecast)
        d_ahead = self._distance_ahead(d_now)
        if self.committed and h > self.landing.abort_below_m and (
                not window or self._strayed(d_ahead, "go_around")):
            self.committed, self.committed_at = False, None
            self.counters.go_arounds += 1
        elif (not self.committed and window and h <= self.landing.decision_height_m + SETTLED_M
              and d_ahead <= self._commit_distance()):
            self.committed, self.committed_at = True, step
            self.counters.commits += 1
        self._hold(h, d_ahead)
        self._usable_at, self._step = (step if usable else None), step
        # A hold keeps the height to the pad itself (a push would lower it by p) and, above
        # abort_below_m, the UAV is not on the pad: it ends the push as a go-around does.
        self.pushing = self.committed and self._held is None and (
            self.pushing or h <= self.config.landing_tolerance_m)
        self._floor = (self._held or 0.0) if self.committed else self._waiting_floor(d_now)

    def _distance_ahead(self, d_now: float) -> float:
        """The distance the distance rules test: the current one; with ``distance_lead_s``
        the one its rate over ``RATE_SPAN_S`` reaches that far ahead, never less than the
        current one (a UAV swept across the centre by a gust passes it at speed)."""
        self._recent.append(d_now)
        lead = self.landing.distance_lead_s
        if lead is None or len(self._recent) < 2:
            return d_now
        rate = (self._recent[-1] - self._recent[0]) / ((len(self._recent) - 1)
                                                       * self.config.sample_time)
        return d_now + lead * max(rate, 0.0)

    def _commit_distance(self) -> float:
        """The farthest current distance (m) a window commits at."""
        if self.landing.commit_distance_m is None or not self._centring():
            return self.config.safety.d_l - DRIFT_ALLOWANCE_M
        return self.landing.commit_distance_m

    def _strayed(self, d_now: float, action: str) -> bool:
        """Whether a committed UAV is beyond ``go_around_distance_m`` with ``off_centre`` this
        ``action``."""
        limit = self.landing.go_around_distance_m
        return (limit is not None and self.landing.off_centre == action and d_now > limit
                and self._centring())

    def _centring(self) -> bool:
        """Whether the distance rules still apply: within ``centre_wait_s`` of waiting and
        holding over the pad (the longer a UAV waits in a gusty wind, the likelier the gust
        it cannot hold its position in)."""
        limit = self.landing.centre_wait_s
        return limit is None or self._centre_steps * self.config.sample_time <= limit

    def _hold(self, h: float, d_now: float) -> None:
        """``off_centre: hold``: a committed UAV that strays above ``abort_below_m`` keeps the
        height it had then until it is back within the commit distance, or ``centre_wait_s``
        is over (then the commit distance is d_l − 0.25 m: a UAV held beyond it would hold on)."""
        if not self.committed or not self._centring() or (
                self._held is not None and d_now <= self._commit_distance()):
            self._held = None
        elif (self._held is None and h > self.landing.abort_below_m
              and self._strayed(d_now, "hold")):
            self._held = float(h)

    def _waiting_floor(self, d_now: float) -> float:
        """The decision height, and once the UAV has waited over the pad, at least h_min of
        its current distance plus the drift allowance."""
        floor = self.landing.decision_height_m
        if self.counters.wait_steps:
            drifted = planned_min_height(d_now + DRIFT_ALLOWANCE_M, self.config.safety)
            floor = max(floor, float(drifted))
        return floor

    def fields(self, start: int, forecast, length: int) -> dict:
        """The θ fields over ``length`` entries from step ``start`` after :meth:`update`:
        the pad where the forecast is usable (else a pad at rest), the floor of the decision."""
        usable = forecast is not None and self._usable_at is not None
        pad, sigma = self._pad(start, forecast, length) if usable else (np.zeros((length, 2)),
                                                                        np.zeros(length))
        floor = np.full(length, self._floor)
        if self._floor > 0:
            floor += self._rise_ahead(pad[:, 0])
            if usable and self.landing.floor_band_s > 0:
                floor += (self.landing.floor_band_s * self.landing.band_sigmas
                          * np.asarray(forecast.sigma_vertical_speed)[self._entries(
                              start, forecast, length)])
        margin = self.landing.band_sigmas * sigma
        if self.pushing and self.landing.touchdown_push_m > 0:
            pad, margin = self._pushed(start, pad, margin)
        return {"pad": pad, "pad_margin": margin, "floor": floor}

    def _pushed(self, start: int, pad: np.ndarray, margin: np.ndarray):
        """``landing.touchdown_push_m`` p: at the entries after the step of the last
        :meth:`update`, the pad p lower and rising k_l·p faster, and the margin p wider.

        Only once the committed UAV's measured height has come within the landing tolerance
        and no touchdown ended the run (it believes itself on the pad and is not): where its
        estimate is right, it has touched down by then and nothing changes. From the commit
        on it sped every descent up to the row's cap at contact for nothing (measured, the
        first 37 dev pairs at 5 cm: closing p50 0.14 → 0.16, p95 0.25 → 0.34 m/s, landing
        time p50 15.6 → 15.5 s).

        A common offset of the pad height changes nothing: x0 is the measured height above
        the pad and the drift A π[k] − π[k+1] is blind to it (A's first column is [1, 0]).
        Any pad π' keeps the UAV's own motion s = r + π' the paper's model (the drift is
        A π'[k] − π'[k+1]); π' only says what the rows and the cost call height and closing
        speed. Shifted from entry 1 on, the drift of entry 0 gains [p, −k_l·p], so the
        problem's h = h_t + p and ḣ = ḣ_t − k_l·p for k ≥ 1, with h_t the height to the
        predicted pad: the cost pulls h_t to −p (the UAV descends until contact, whatever
        centimetres its estimate is off) and the committed floor h ≥ 0 becomes h_t ≥ −p. The
        touchdown row −ḣ ≤ k_l·h + closing becomes −ḣ_t ≤ k_l·h_t + closing: the push does not
        raise its closing-speed cap (a pad lower only would raise it at the contact by k_l·p;
        measured, sea state 3, 42 held-out pairs with p = 5 cm: closing p95 0.28 → 0.39 m/s).
        The UAV's own speed w = ḣ + ż̂_pad, bounded by the soft speed row, is unchanged. The
        safety row h ≥ h_min(d) + margin holds for h_t unchanged outside the landing disc (the
        margin, counted only there, gains p); inside it h_min = 0: h_t ≥ −p, the deck. An x0
        taken from a plan at a later step (the cascade's next outer problem starts from its
        inner plan c steps ahead, already shifted) gets every entry shifted: "after the
        current step", not "after entry 0"."""
        push = self.landing.touchdown_push_m
        ahead = start + np.arange(len(margin)) > self._step
        pad = pad + np.outer(ahead, [-push, touchdown_row(self.config)[0] * push])
        return pad, margin + push * ahead

    def _rise_ahead(self, pad_height: np.ndarray) -> np.ndarray:
        """How far the predicted pad rises above each entry faster than the UAV can climb
        (``CLIMB_SHARE`` of its w_max): max over j ≥ k of ẑ_pad[j] − ẑ_pad[k] − w·(t_j − t_k),
        at least 0. A waiting UAV keeps its floor this much higher, so a deck rising faster
        than it climbs does not catch it (sea state 4: 1.27 m/s against w_max 1 m/s caught
        one at 0.5 m, tilted 12.6°)."""
        climb = CLIMB_SHARE * self.config.uav.vertical.speed_bounds[1]
        q = pad_height - climb * self.config.sample_time * np.arange(len(pad_height))
        return np.maximum.accumulate(q[::-1])[::-1] - q

    def pad_now(self, step: int, forecast) -> np.ndarray | None:
        """[ẑ_pad, ż̂_pad] the forecast predicts for ``step``, None if it is not usable."""
        if not self._usable(step, forecast):
            return None
        k = self._entries(step, forecast, 1)[0]
        return np.array([forecast.height[k], forecast.vertical_speed[k]], dtype=float)

    def _usable(self, step: int, forecast) -> bool:
        if forecast is None or not forecast.converged:
            return False
        return (step - forecast.valid_from_step) * self.config.sample_time <= FORECAST_MAX_AGE_S

    def _entries(self, step: int, forecast, length: int) -> np.ndarray:
        """Indices of the forecast's entries for steps step … step + length − 1 (the last one
        repeated past its end)."""
        j = step - forecast.valid_from_step
        return np.clip(np.arange(j, j + length), 0, len(forecast.height) - 1)

    def _pad(self, step: int, forecast, length: int):
        k = self._entries(step, forecast, length)
        pad = np.column_stack([forecast.height[k], forecast.vertical_speed[k]])
        return pad, np.asarray(forecast.sigma_height)[k]

    def _limits(self) -> tuple[float, float]:
        """The window's limits in force: the ``late_*`` ones after ``max_wait_s`` over the
        pad (waiting is bounded)."""
        if self.counters.wait_steps * self.config.sample_time > self.landing.max_wait_s:
            return self.landing.late_closing_speed_mps, self.landing.late_tilt_deg
        return self.landing.max_closing_speed_mps, self.landing.max_tilt_deg

    def _window(self, step: int, h: float, forecast) -> bool:
        """The forecast around the predicted contact: closing speed and tilt within limits.

        To commit, the tilt plus κ bands over ± ``contact_span_s`` around the contact time
        predicted from ``h`` (the descent's duration is uncertain: the UAV's vertical lag, the
        forecast revised on the way down). Committed, the UAV goes around only when the
        forecast's mean tilt at the predicted contact exceeds the go-around limit: the band and
        that limit are the hysteresis (a forecast revised by a fraction of its band does not
        turn every descent into a go-around: with the strict limit on the mean, 2 of the
        first 3 sea-state-3 to 5 draws went around twice and landed at 38 s). Closing speed: the
        vertical problems replan on every forecast relative to the pad, so its error at
        contact is the pad-speed error until the next forecast: the band of the entry one
        forecast period and one step after the forecast's start (whatever its age, or the
        check would flicker with it) — not the band seconds ahead. It gates the commit only.
        And the UAV must be able to follow the deck meanwhile (:meth:`_follows`)."""
        dt = self.config.sample_time
        max_closing, max_tilt = self._limits()
        since = 0 if self.committed_at is None else step - self.committed_at
        lag = max(self.lag_steps - since, 0)
        descent, follows = self._descent(step + lag, h, forecast)
        t_c = lag * dt + descent
        if self.committed:
            at = self._entries(step + int(round(t_c / dt)), forecast, 1)
            go_around = (self.landing.late_tilt_deg if self.landing.go_around_tilt_deg is None
                         else self.landing.go_around_tilt_deg)
            return bool(forecast.tilt_deg[at][0] <= go_around)
        span_s = self.landing.contact_span_s
        first = int(np.floor(max(t_c - span_s, 0.0) / dt))
        last = int(np.ceil((t_c + span_s) / dt))
        span = self._entries(step + first, forecast, last - first + 1)
        kappa = self.landing.band_sigmas
        kappa_tilt = kappa if self.landing.tilt_band_sigmas is None else self.landing.tilt_band_sigmas
        tilt = float(np.max(forecast.tilt_deg[span] + kappa_tilt * forecast.sigma_tilt_deg[span]))
        fresh = min(self.period_steps + 1, len(forecast.height) - 1)
        closing = -touchdown_row(self.config)[1] + kappa * forecast.sigma_vertical_speed[fresh]
        quiet = self._deck_quiet(step + int(round(t_c / dt)), forecast)
        return bool(closing <= max_closing and tilt <= max_tilt and follows and quiet)

    def _deck_quiet(self, at: int, forecast) -> bool:
        """Whether the pad's predicted vertical speed and upward acceleration at the contact
        step ``at`` are within ``max_pad_rise_mps`` / ``max_pad_accel_mps2`` (measured: the
        hard contacts came on a deck rising and still accelerating upward, where the plan
        did not climb with the deck in time). The acceleration is the central difference of
        the predicted speed over ± ``ACCEL_SPAN_S``, over the entries the forecast has (its
        last entry repeated would flatten the difference: no acceleration past its end); with
        fewer than two of them there is no window. Written as ``not ... <=`` so that a non-finite value refuses."""
        rise, accel = self.landing.max_pad_rise_mps, self.landing.max_pad_accel_mps2
        if rise is None and accel is None:
            return True
        dt, n = self.config.sample_time, max(int(round(ACCEL_SPAN_S / self.config.sample_time)), 1)
        k = self._entries(at - n, forecast, 2 * n + 1)
        w = np.asarray(forecast.vertical_speed, dtype=float)
        if rise is not None and not w[k[n]] <= rise:
            return False
        if accel is None:
            return True
        return bool(k[-1] > k[0] and (w[k[-1]] - w[k[0]]) / ((k[-1] - k[0]) * dt) <= accel)

    def _descent(self, start: int, h: float, forecast) -> tuple[float, bool]:
        """(duration (s), whether the UAV can fly it) of the descent from ``h`` starting at
        step ``start``: the touchdown row's profile (:func:`contact_time`, :meth:`_follows`);
        with ``saturated_descent``, where the UAV cannot follow a falling deck on it, the
        slower descent at its own ``CLIMB_SHARE``·w_min, integrated over the forecast."""
        descent = contact_time(h, self.config)
        follows = self._follows(start, h, descent, forecast)
        if follows or not self.landing.saturated_descent:
            return descent, follows
        dt, (w_min, w_max) = self.config.sample_time, self.config.uav.vertical.speed_bounds
        entries = self._entries(start, forecast, len(forecast.height))
        pad = forecast.vertical_speed[entries[:len(entries) - int(entries[0])]]
        k_l, w_min_land = touchdown_row(self.config)
        for k, w_pad in enumerate(pad):
            if h <= self.config.landing_tolerance_m:
                return k * dt, True
            rate = max(-(k_l * max(h, 0.0) - w_min_land), CLIMB_SHARE * w_min - w_pad)
            if w_pad + rate > w_max:  # a deck rising faster than the UAV can climb
                return descent, False
            h += rate * dt
        return descent, False  # no contact within the forecast

    def _follows(self, start: int, h: float, descent: float, forecast) -> bool:
        """Whether the UAV's own speed stays within its bounds down a descent from step
        ``start`` lasting ``descent`` s: the pad's predicted vertical speed plus the descent's
        ḣ (:func:`descent_rates`) at each step until the contact (a UAV that cannot follow a
        falling deck saturates and descends slower than its contact time: measured, 2 s
        instead of 1.5 s from 0.5 m, then a go-around on the revised tilt)."""
        dt, (w_min, w_max) = self.config.sample_time, self.config.uav.vertical.speed_bounds
        ahead = np.arange(int(np.ceil(descent / dt)) + 1)
        own = (forecast.vertical_speed[self._entries(start, forecast, len(ahead))]
               + descent_rates(h, self.config, ahead * dt))
        return bool(np.all(own >= w_min) and np.all(own <= w_max))
