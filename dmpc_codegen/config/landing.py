"""Schema section ``landing:``: how the UAV treats the deck it lands on.

``deck: fixed`` is the paper (problem (2) plans the height above a pad that does not move);
``deck: predicted`` is a USV that predicts its pad's motion from its own deck sensor
(``world.sensors.deck``) with :mod:`dmpc_codegen.estimation.deck`. The predictor's settings
are here so that the same values serve simulation and the deployed USV agent.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import model_validator

from .fields import ConfigModel, Range, RuleError

Seconds = Annotated[float, Range(gt=0, le=600.0)]


class DeckPredictorParams(ConfigModel):
    """``regression``: the best linear predictor of each lead fitted by least squares on the
    deck's own recent past; ``oscillators``: a Kalman filter over a bank of damped harmonic
    oscillators per degree of freedom (pad heave, roll, pitch), frequencies re-identified from
    the periodogram of a recent window (:mod:`dmpc_codegen.estimation`, where the choice is
    argued and measured)."""

    method: Literal["regression", "oscillators"] = "regression"
    """Which predictor (``bench deck-prediction --method`` compares them)."""
    regression_hz: Annotated[float, Range(gt=0, le=1000.0)] = 5.0
    """``regression``: the samples are averaged in blocks down to this rate (Hz)."""
    lags_s: Seconds = 8.0
    """``regression``: how far back (s) the regressor reaches (lags_s × regression_hz block
    means of pad height and vertical speed, or of roll and pitch)."""
    warmup_lags_s: Seconds = 4.0
    """``regression``: the lag span (s) of a second, smaller regression that is fitted sooner;
    per lead the forecast takes whichever of the two (or the mean) has the lower estimated
    prediction error (Akaike's final prediction error)."""
    cross_channels: bool = True
    """``regression``: each pair's regressor holds the other pair's lags too (roll and pitch
    see the same waves as the heave)."""
    memory_s: Seconds = 600.0
    """``regression``: the time constant (s) of the exponential forgetting of the fit."""
    max_lead_s: Seconds = 8.0
    """``regression``: the longest lead (s) fitted; beyond it the forecast is the mean with
    the signal's spread."""
    ridge: Annotated[float, Range(ge=0, le=1.0)] = 1e-5
    """``regression``: the ridge added to the regressors' Gram, relative to its mean diagonal."""
    warmup_ridge: Annotated[float, Range(ge=0, le=1.0)] = 1e-3
    """``regression``: the ridge of the warm-up model (``warmup_lags_s``), which is fitted
    from few samples."""
    oscillators: Annotated[int, Range(ge=1, le=64)] = 32
    """``oscillators``: oscillators per degree of freedom: a comb of lines over the band of the window's
    periodogram (state 1 + 2·oscillators per DOF)."""
    window_s: Seconds = 60.0
    """``oscillators``: length (s) of the window of measurements the frequencies are identified from (its
    frequency resolution is 2π/window_s rad/s; WORLD.md: 30–60 s)."""
    reidentify_every_s: Seconds = 5.0
    """Period (s) of the re-identification (``regression``: the refit), in measurement time."""
    warmup_s: Seconds = 20.0
    """Measurements (s) needed before the first identification (``regression``: before the
    refits start; its warm-up model also needs 1.5 pairs per unknown, ~16 s of samples);
    until then the forecast holds the latest measurement and says it has not converged."""
    sliced: bool = True
    """``oscillators``: an identification advances one slice per delivered sample; false:
    all of it inside the sample that makes it due (tens of ms in one control step; kept so
    ``bench deck-prediction`` times both)."""
    process_noise_scale: Annotated[float, Range(gt=0, le=100.0)] = 1.0
    """``oscillators``: scales every oscillator's line half-width ζ_i (rad/s; a quarter of the comb's spacing)
    and with it its process noise q_i = 2 ζ_i P_i: above 1 the filter forgets faster."""
    bias_sigma: Annotated[float, Range(ge=0, le=10.0)] = 0.005
    """``oscillators``: σ of the random walk of each degree of freedom's mean (unit/√s: m/√s for the pad
    height, rad/√s for roll and pitch)."""

    @model_validator(mode="after")
    def _warmup_fits_the_window(self) -> DeckPredictorParams:
        if self.warmup_s > self.window_s:
            raise RuleError("warmup_s", f"must be at most {{prefix}}window_s "
                            f"({self.window_s:g}), got {self.warmup_s:g}")
        return self


class LandingParams(ConfigModel):
    """The deck the UAV's problems plan against."""

    deck: Literal["fixed", "predicted"] = "fixed"
    """``fixed``: the paper, the pad does not move in the UAV's problems; ``predicted``: the
    USV predicts its pad's height, vertical speed and tilt and sends the forecast."""
    deck_predictor: DeckPredictorParams = DeckPredictorParams()
    """Settings of the USV's deck-motion predictor (used with ``deck: predicted``)."""
    decision_height_m: Annotated[float, Range(gt=0, le=10.0)] = 0.5
    """``predicted``: the height above the predicted pad (m) the UAV holds, tracking the
    deck's heave, until the forecast shows a touchdown window; it climbs back to it after a
    go-around, and never goes below it without a fresh, converged forecast."""
    max_closing_speed_mps: Annotated[float, Range(gt=0, le=5.0)] = 0.5
    """A window: the predicted closing speed at contact (the UAV's descent plus the pad's
    rise, its 1-σ band added) at most this (m/s)."""
    max_tilt_deg: Annotated[float, Range(gt=0, le=45.0)] = 5.0
    """A window: the predicted pad tilt around the contact (plus ``tilt_band_sigmas`` of its
    band) at most this (deg); a committed UAV goes around when it exceeds ``late_tilt_deg``."""
    band_sigmas: Annotated[float, Range(ge=0, le=10.0)] = 1.0
    """κ: the forecast's 1-σ bands count κ times — in the window test and as the margin the
    safety row keeps above h_min(d) outside the landing disc."""
    tilt_band_sigmas: Annotated[float, Range(ge=0, le=10.0)] | None = 0.0
    """κ of the tilt in the window test (null: ``band_sigmas``). The tilt forecast's band
    seconds ahead is as wide as the deck's own tilt (σ 4–6° at 1.5 s in sea states 3–5,
    against a median tilt of 4°): with κ = 1 a 5° window never opens."""
    abort_below_m: Annotated[float, Range(ge=0, le=10.0)] = 0.1
    """Below this height above the pad a closing window no longer triggers a go-around
    (there is no time to climb away): the descent completes."""
    max_wait_s: Annotated[float, Range(gt=0, le=600.0)] = 8.0
    """After this long waiting at the decision height, the window limits widen to
    ``late_closing_speed_mps`` / ``late_tilt_deg`` (waiting is bounded)."""
    late_closing_speed_mps: Annotated[float, Range(gt=0, le=5.0)] = 0.7
    """The closing-speed limit of a window after ``max_wait_s``."""
    late_tilt_deg: Annotated[float, Range(gt=0, le=45.0)] = 7.0
    """The tilt limit of a window after ``max_wait_s``."""
    contact_span_s: Annotated[float, Range(ge=0, le=5.0)] = 0.5
    """A window: the tilt must hold within the limit this long (s) either side of the
    predicted contact (the descent's duration is uncertain)."""
    max_pad_rise_mps: Annotated[float, Range(ge=-5.0, le=5.0)] | None = None
    """A window: the pad's predicted vertical speed (m/s, up positive) at the predicted
    contact at most this (a contact near a crest or on a descending deck: a deck rising into
    the UAV turns the forecast's speed error into closing speed); null: no such limit."""
    max_pad_accel_mps2: Annotated[float, Range(ge=-20.0, le=20.0)] | None = None
    """A window: the pad's predicted upward acceleration (m/s²) at the predicted contact at
    most this (not a trough about to rise); null: no such limit."""
    floor_band_s: Annotated[float, Range(ge=0, le=10.0)] = 0.0
    """A waiting UAV's floor rises by this (s) times κ times the forecast's vertical-speed band
    at each entry (a deck rising faster than forecast gains that much on the UAV before it
    reacts); 0: the decision height and the predicted rise only."""
    go_around_tilt_deg: Annotated[float, Range(gt=0, le=45.0)] | None = None
    """A committed UAV goes around when the forecast's mean tilt at the predicted contact
    exceeds this (deg, at least ``late_tilt_deg``: the hysteresis over the commit's limits);
    null: ``late_tilt_deg``.
    Set apart, ``late_tilt_deg`` can keep a late window's tilt at ``max_tilt_deg``."""
    observe_own_vertical: bool = False
    """With ``estimation.disturbance: on``: the UAV's vertical disturbance observer takes its
    own vertical state (the measured height above the pad plus the forecast pad) instead of
    the height above the pad, whose swing with the deck it would read as a disturbance that
    the problems, planning relative to the predicted pad, then count twice."""
    touchdown_k_l: Annotated[float, Range(ge=0, le=10.0)] | None = 1.0
    """``predicted``: k_l (1/s) of the touchdown row on the closing speed,
    −ḣ ≤ k_l·h + ``touchdown_closing_mps``; null: ``uav.vertical.k_l``. A steeper profile
    descends as fast from the decision height and touches down slower."""
    touchdown_closing_mps: Annotated[float, Range(gt=0, le=5.0)] | None = 0.15
    """``predicted``: the closing speed (m/s) the touchdown row allows at contact (h = 0);
    null: −``uav.vertical.w_min_land``."""
    touchdown_push_m: Annotated[float, Range(ge=0, le=0.5)] = 0.0
    """``predicted``: once committed and its own height estimate within
    ``landing_tolerance_m`` (until a go-around or a hold), the vertical problems aim this far
    (m) below the predicted pad, so that a UAV whose height estimate reads the pad a few
    centimetres early keeps descending until contact instead of hovering over the deck
    (:meth:`~dmpc_codegen.agents.touchdown_window.TouchdownTiming.fields`); 0: at the pad.
    The touchdown row's closing-speed cap is that of the pad (the pad it plans against also
    rises k_l times this faster), so the aim goes no deeper than closing / k_l (0.15 m)."""
    commit_distance_m: Annotated[float, Range(gt=0, le=10.0)] | None = None
    """``predicted``: a window commits only while the UAV's current horizontal distance to the
    pad is at most this (m); null: ``safety.d_l`` less the drift allowance (0.25 m)."""
    go_around_distance_m: Annotated[float, Range(gt=0, le=10.0)] | None = None
    """``predicted``: a committed UAV above ``abort_below_m`` farther than this (m) from the pad
    acts as ``off_centre`` says (a gust carrying it off the centre in the last decimetres);
    null: only out of the landing disc (a go-around)."""
    off_centre: Literal["go_around", "hold"] = "go_around"
    """Beyond ``go_around_distance_m``: ``go_around`` climbs back to the decision height and
    waits for a new window; ``hold`` keeps the height it has until the distance is back within
    ``commit_distance_m``, then descends on."""
    distance_lead_s: Annotated[float, Range(gt=0, le=5.0)] | None = None
    """The distance the commit (``commit_distance_m``, or its null default) and
    ``go_around_distance_m`` test: the current one plus this (s) times its rate of growth over
    the last 0.1 s; null: the current one."""
    centre_wait_s: Annotated[float, Range(gt=0, le=600.0)] | None = None
    """The distance rules apply for this long (s) of waiting and holding over the pad; after
    it the commit distance is d_l − 0.25 m again and a hold ends (waiting is bounded); null:
    no bound."""
    saturated_descent: bool = False
    """A descent over a deck falling faster than the UAV can follow on the touchdown row's
    profile (its own speed below w_min) is a window candidate too: its contact time is that of
    the slower descent at 0.8·w_min (later), where the window is tested; false: no window."""

    @model_validator(mode="after")
    def _late_limits_are_wider(self) -> LandingParams:
        if self.late_closing_speed_mps < self.max_closing_speed_mps:
            raise RuleError("late_closing_speed_mps", f"must be at least {{prefix}}"
                            f"max_closing_speed_mps ({self.max_closing_speed_mps:g}), got "
                            f"{self.late_closing_speed_mps:g}")
        if self.late_tilt_deg < self.max_tilt_deg:
            raise RuleError("late_tilt_deg", f"must be at least {{prefix}}max_tilt_deg "
                            f"({self.max_tilt_deg:g}), got {self.late_tilt_deg:g}")
        if self.go_around_tilt_deg is not None and self.go_around_tilt_deg < self.late_tilt_deg:
            # Below it a late window commits on a mean tilt the next step's re-check refuses:
            # a commit and a go-around every other step.
            raise RuleError("go_around_tilt_deg", f"must be at least {{prefix}}late_tilt_deg "
                            f"({self.late_tilt_deg:g}), got {self.go_around_tilt_deg:g}")
        if self.touchdown_push_m > 0 and self.deck != "predicted":
            # It moves the predicted pad of a committed UAV; a fixed deck has neither.
            raise RuleError("touchdown_push_m", f"needs {{prefix}}deck: predicted, got "
                            f"{{prefix}}deck: {self.deck}")
        go_around, commit = self.go_around_distance_m, self.commit_distance_m
        if go_around is not None and (commit is None or go_around < commit):
            # Within the commit distance a commit and a go-around would alternate step by step
            # (null commits up to d_l − 0.25 m).
            limit = "set" if commit is None else f"at most it ({commit:g})"
            raise RuleError("go_around_distance_m", f"needs {{prefix}}commit_distance_m {limit}, "
                            f"got {go_around:g}")
        if self.abort_below_m >= self.decision_height_m:
            raise RuleError("abort_below_m", f"must be below {{prefix}}decision_height_m "
                            f"({self.decision_height_m:g}), got {self.abort_below_m:g}")
        return self

    @model_validator(mode="after")
    def _distance_rules_take_effect(self) -> LandingParams:
        # A distance rule the others leave without effect is refused, not dropped: off_centre
        # acts only beyond go_around_distance_m, centre_wait_s bounds only the set rules.
        if self.off_centre != "go_around" and self.go_around_distance_m is None:
            raise RuleError("off_centre", f"needs {{prefix}}go_around_distance_m set, got "
                            f"{self.off_centre}")
        if self.centre_wait_s is not None and self.commit_distance_m is None:
            raise RuleError("centre_wait_s", f"needs {{prefix}}commit_distance_m set, got "
                            f"{self.centre_wait_s:g}")
        return self
