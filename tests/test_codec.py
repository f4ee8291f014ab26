"""The deployment wire format: round trips, and a decoder that rejects garbage without crashing."""

import struct
import zlib

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from dmpc_codegen.agents.messages import InputMessage, StateMessage, TrajectoryMessage
from dmpc_codegen.config import config_from_dict
from dmpc_codegen.deploy import codec
from dmpc_codegen.deploy.admission import (REPLAY_WINDOW, RESYNC_STEPS, Decoder, Expectation,
                                           expectation_for)
from dmpc_codegen.deploy.codec import Bye, DecodeError, Encoder, Hello, Kind, Start

N = 20


def trajectory_decoder(max_age=N):
    return Decoder(Expectation("usv", {Kind.TRAJECTORY: (N, 4)}, {Kind.TRAJECTORY: max_age}))


def trajectory(start=3, seed=0):
    return TrajectoryMessage("usv", start, np.random.default_rng(seed).normal(size=(N + 1, 4)))


def test_trajectory_round_trip_and_size():
    message = trajectory()
    data = Encoder("usv").encode(message, send_time=12.5)
    assert len(data) == codec.message_size(Kind.TRAJECTORY, N, 4) == 38 + (N + 1) * 4 * 8
    packet = trajectory_decoder().decode(data, step=5)
    h = packet.header
    assert h.kind == Kind.TRAJECTORY and h.sender == "usv" and h.seq == 0 and h.session == 0
    assert h.send_time == 12.5 and h.iteration == 3 and h.sent_step == 3 and h.horizon == N
    assert np.array_equal(packet.message.trajectory, message.trajectory)
    assert packet.message.start_step == 3 and packet.message.sent_step == 3


def test_float32_payload_is_half_the_size():
    data = Encoder("usv", float32=True).encode(trajectory())
    assert len(data) == codec.message_size(Kind.TRAJECTORY, N, 4, float32=True)
    packet = trajectory_decoder().decode(data, step=3)
    assert np.allclose(packet.message.trajectory, trajectory().trajectory, atol=1e-6)


def test_centralized_state_and_input_round_trip():
    config = config_from_dict({"horizon": N})
    enc_usv, enc_uav = Encoder("usv"), Encoder("uav")
    at_uav = Decoder(expectation_for("uav", config, "centralized"))
    at_usv = Decoder(expectation_for("usv", config, "centralized"))
    state = at_uav.decode(enc_usv.encode(StateMessage("usv", 7, np.arange(4.0))), 7).message
    assert isinstance(state, StateMessage) and state.step == 7
    assert np.array_equal(state.state, np.arange(4.0))
    u = at_usv.decode(enc_uav.encode(InputMessage("uav", 7, np.array([0.5, -1.0]))), 8).message
    assert isinstance(u, InputMessage) and np.array_equal(u.input, [0.5, -1.0])
    assert len(enc_usv.encode(StateMessage("usv", 7, np.zeros(4)))) == 38 + 32


def test_control_records_round_trip():
    enc, dec = Encoder("usv"), Decoder(Expectation("usv", {}, {}))
    hello = Hello(b"12345678", "cascade", 0xDEADBEEF, (1.0, -2.5, 0.25, 3.0))
    assert dec.decode(enc.control(hello)).message == hello
    start = Start(0.25, 7, (-4.0, 0.5, 1e-3, -2.0))
    assert dec.decode(enc.control(start)).message == start
    assert dec.decode(enc.control(Bye("landed"))).message == Bye("landed")


def _reject(decoder, data, step, reason):
    with pytest.raises(DecodeError) as info:
        decoder.decode(data, step)
    assert info.value.reason == reason, info.value


def test_each_rejection_has_its_own_reason_and_counter():
    enc, dec = Encoder("usv"), trajectory_decoder()
    first = enc.encode(trajectory(start=10))
    dec.decode(first, 10)
    _reject(dec, first, 10, "duplicate")
    _reject(dec, enc.encode(trajectory(start=0)), 40, "stale")
    _reject(dec, enc.encode(trajectory(start=60)), 40, "future")
    bad = trajectory().trajectory.copy()
    bad[4, 2] = np.nan
    _reject(dec, enc.encode(TrajectoryMessage("usv", 41, bad)), 41, "non_finite")
    _reject(dec, enc.encode(TrajectoryMessage("usv", 41, np.zeros((N, 4)))), 41, "wrong_size")
    _reject(dec, enc.encode(StateMessage("usv", 41, np.zeros(4))), 41, "wrong_size")
    _reject(dec, Encoder("uav").encode(trajectory(start=41)), 41, "sender")
    flipped = bytearray(enc.encode(trajectory(start=41)))
    flipped[40] ^= 0xFF
    _reject(dec, bytes(flipped), 41, "malformed")
    _reject(dec, b"DM\x01", 41, "malformed")
    body = bytearray(enc.encode(trajectory(start=41))[:-4])
    body[2] = 1  # version 1
    _reject(dec, bytes(body) + struct.pack("<I", zlib.crc32(body)), 41, "version")
    _reject(dec, Encoder("usv", key=b"k" * 16).encode(trajectory(start=41)), 41, "auth")
    dec.decode(enc.encode(trajectory(start=41)), 41)  # still accepts good frames
    dec.lock(9)
    _reject(dec, enc.encode(trajectory(start=41)), 41, "session")
    assert dec.counters["accepted"] == 2
    for reason in ("duplicate", "stale", "future", "non_finite", "wrong_size", "sender",
                   "malformed", "version", "auth", "session"):
        assert dec.counters[reason] >= 1, reason
    assert set(dec.counters) - {"accepted"} <= set(codec.REASONS)


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.binary(max_size=800))
def test_random_bytes_never_crash_the_decoder(data):
    dec = trajectory_decoder()
    assert dec.accept(data, 5) is None
    assert dec.rejected() == 1


def _resealed(body: bytes) -> bytes:
    return body + struct.pack("<I", zlib.crc32(body))


def _mutated(data, encoded: bytes) -> bytes:
    """``encoded`` with up to six bytes changed and maybe cut, its CRC made valid again."""
    body = bytearray(encoded[:-4])
    for _ in range(data.draw(st.integers(1, 6))):
        i = data.draw(st.integers(0, len(body) - 1))
        body[i] = data.draw(st.integers(0, 255))
    cut = data.draw(st.integers(0, len(body)))
    return _resealed(bytes(body[:cut] if data.draw(st.booleans()) else body))


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.data())
def test_mutated_valid_messages_are_decoded_or_rejected_cleanly(data):
    """Valid CRC over mutated headers/payloads: every outcome is a Packet or a DecodeError."""
    enc, dec = Encoder("usv"), trajectory_decoder()
    mutated = _mutated(data, enc.encode(trajectory(start=5)))
    try:
        packet = dec.decode(mutated, data.draw(st.integers(-5, 100)))
    except DecodeError:
        return
    traj = packet.message.trajectory
    assert traj.shape == (N + 1, 4) and np.all(np.isfinite(traj))


@settings(max_examples=200, deadline=None)
@given(st.lists(st.integers(0, 200), min_size=1, max_size=60))
def test_replay_window_admits_each_sequence_number_once_within_the_window(order):
    """Against an independent model of RFC 4303: admitted iff unseen and in (h − W, h + W]."""
    enc = Encoder("usv")
    messages = [enc.encode(trajectory(start=0)) for _ in range(201)]
    dec = trajectory_decoder(max_age=10**6)
    highest, seen, expected = None, set(), []
    for i in order:
        ok = i not in seen and (highest is None or highest - REPLAY_WINDOW < i <= highest + REPLAY_WINDOW)
        if ok:
            seen.add(i)
            highest = i if highest is None else max(highest, i)
        expected.append(ok)
    assert [dec.accept(messages[i], 0) is not None for i in order] == expected
    assert dec.counters["accepted"] + dec.rejected() == len(order)


def _with_seq(frame: bytes, seq: int) -> bytes:
    """A copy of ``frame`` with another sequence number and a valid CRC (a forgery)."""
    body = bytearray(frame[:-4])
    struct.pack_into("<I", body, 10, seq)
    return _resealed(bytes(body))


def test_forged_sequence_number_costs_at_most_one_message():
    """One frame with sequence number 0xFFFFFFF0 (valid header and CRC) must not make the
    decoder reject every later real frame as out of order."""
    enc, dec = Encoder("usv"), trajectory_decoder()
    real = [enc.encode(trajectory(start=k), sent_step=k) for k in range(130)]
    for k in range(5):
        dec.decode(real[k], k)
    with pytest.raises(DecodeError) as info:
        dec.decode(_with_seq(real[5], 0xFFFFFFF0), 5)
    assert info.value.reason == "beyond_window"
    accepted = sum(dec.accept(real[k], k) is not None for k in range(5, 130))
    assert accepted == 125  # every real frame after the forgery


def test_forgery_inside_the_window_costs_exactly_the_frame_it_collides_with():
    enc, dec = Encoder("usv"), trajectory_decoder()
    real = [enc.encode(trajectory(start=k), sent_step=k) for k in range(40)]
    for k in range(5):
        dec.decode(real[k], k)
    dec.decode(_with_seq(real[5], 12), 5)  # admitted: the CRC cannot tell (see --key-file)
    lost = [k for k in range(5, 40) if dec.accept(real[k], k) is None]
    assert lost == [12]


def test_replayed_frames_are_rejected():
    enc, dec = Encoder("usv"), trajectory_decoder(max_age=10**6)
    real = [enc.encode(trajectory(start=k), sent_step=k) for k in range(REPLAY_WINDOW + 10)]
    for k, frame in enumerate(real):
        dec.decode(frame, k)
    _reject(dec, real[-3], len(real), "duplicate")
    _reject(dec, real[0], len(real), "replay")


def test_frames_of_another_session_are_rejected_as_such():
    dec = trajectory_decoder()
    dec.lock(0x1234)
    ours, other = Encoder("usv", session=0x1234), Encoder("usv", session=0x9999)
    dec.decode(ours.encode(trajectory(start=3)), 3)
    with pytest.raises(DecodeError) as info:
        dec.decode(other.encode(trajectory(start=3)), 3)
    assert info.value.reason == "session" and info.value.frame.header.session == 0x9999
    assert dec.counters == {"accepted": 1, "session": 1}


def test_a_gap_longer_than_the_window_resynchronizes_after_silence():
    """A sender that kept counting through a long outage is re-admitted, not locked out."""
    enc, dec = Encoder("usv"), trajectory_decoder(max_age=10**6)
    frames = [enc.encode(trajectory(start=k), sent_step=k) for k in range(400)]
    for k in range(10):
        dec.decode(frames[k], k)
    # Frames 10..309 never arrive (300 > W); the outage lasted 300 steps. The first frame
    # after it proposes the resync, the second confirms it: one frame lost.
    _reject(dec, frames[310], 310, "resync_candidate")
    assert dec.accept(frames[311], 311) is not None and dec.window.resyncs == 1
    assert all(dec.accept(frames[k], k) is not None for k in range(312, 320))
    # Without the silence, the same jump is a forgery.
    _reject(dec, _with_seq(frames[320], 1000), 320, "beyond_window")
    assert RESYNC_STEPS < REPLAY_WINDOW


def test_a_forgery_right_after_a_silence_costs_at_most_one_real_frame():
    """Review finding: after ≥ RESYNC_STEPS silent steps one forged frame far ahead re-anchored
    the window and the next 17 real frames were rejected as replays."""
    enc, dec = Encoder("usv"), trajectory_decoder(max_age=10**6)
    frames = [enc.encode(trajectory(start=k), sent_step=k) for k in range(120)]
    for k in range(10):
        dec.decode(frames[k], k)
    # A 40-step dropout (frames 10..49 lost), then a forgery with seq 0xFFFFFFF0.
    _reject(dec, _with_seq(frames[50], 0xFFFFFFF0), 50, "resync_candidate")
    admitted = [k for k in range(50, 80) if dec.accept(frames[k], k) is not None]
    assert admitted == list(range(50, 80)) or admitted == list(range(51, 80))
    assert dec.window.highest == enc_seq(frames[79])


def enc_seq(frame: bytes) -> int:
    return struct.unpack_from("<I", frame, 10)[0]


def test_hmac_key_required_and_checked():
    key = b"0123456789abcdef"
    dec = Decoder(Expectation("usv", {Kind.TRAJECTORY: (N, 4)}, {Kind.TRAJECTORY: N}), key=key)
    good = Encoder("usv", key=key).encode(trajectory(start=3))
    assert len(good) == codec.message_size(Kind.TRAJECTORY, N, 4, authenticated=True)
    assert dec.decode(good, 3).message.start_step == 3
    _reject(dec, Encoder("usv").encode(trajectory(start=4)), 4, "auth")
    _reject(dec, Encoder("usv", key=b"another key 1234").encode(trajectory(start=4)), 4, "auth")
    forged = _with_seq(Encoder("usv", key=key).encode(trajectory(start=5)), 99)
    _reject(dec, forged, 5, "auth")  # a valid CRC is not enough with a key
    with pytest.raises(ValueError):
        Encoder("usv", key=b"short")


def test_sent_step_travels_separately_from_the_plan_start():
    """A resent cascade reference: the shift uses start_step, the age uses sent_step."""
    message = TrajectoryMessage("usv", 10, np.zeros((N + 1, 4)), sent_step=15)
    packet = trajectory_decoder().decode(Encoder("usv").encode(message), 16)
    assert packet.message.start_step == 10 and packet.message.sent_step == 15
    assert packet.header.iteration == 10 and packet.header.sent_step == 15


def test_a_plan_exactly_max_age_old_is_admitted_and_one_step_older_is_stale():
    enc, dec = Encoder("usv"), trajectory_decoder(max_age=N)
    dec.decode(enc.encode(trajectory(start=10), sent_step=10), 10 + N)  # age == N
    _reject(dec, enc.encode(trajectory(start=10), sent_step=10), 11 + N, "stale")


def test_a_frame_exactly_max_lead_ahead_is_admitted_and_one_more_is_from_the_future():
    enc, dec = Encoder("usv"), trajectory_decoder()
    lead = dec.expect.max_lead_steps
    dec.decode(enc.encode(trajectory(start=10), sent_step=10 + lead), 10)
    _reject(dec, enc.encode(trajectory(start=10), sent_step=11 + lead), 10, "future")


def test_the_replay_window_edge_is_exactly_the_window_behind_and_ahead():
    """Unseen numbers are admitted in (highest − W, highest + W]: 63 behind yes, 64 behind no."""
    enc, dec = Encoder("usv"), trajectory_decoder(max_age=10**6)
    frames = [enc.encode(trajectory(start=0), sent_step=0) for _ in range(2 * REPLAY_WINDOW + 3)]
    top = REPLAY_WINDOW + 1
    dec.decode(frames[top], 0)
    _reject(dec, frames[top - REPLAY_WINDOW], 0, "replay")
    dec.decode(frames[top - REPLAY_WINDOW + 1], 0)
    _reject(dec, frames[top + REPLAY_WINDOW + 1], 0, "beyond_window")
    dec.decode(frames[top + REPLAY_WINDOW], 0)
    _reject(dec, frames[top], 0, "replay")  # now exactly W behind the highest
    assert dec.window.highest == top + REPLAY_WINDOW


def test_two_copies_of_one_forged_number_after_a_silence_do_not_resync():
    """A resync needs a second frame *above* the first: the same forgery sent twice after a
    silence must not re-anchor the window (which would reject the real frames as replays)."""
    enc, dec = Encoder("usv"), trajectory_decoder(max_age=10**6)
    frames = [enc.encode(trajectory(start=k), sent_step=k) for k in range(120)]
    for k in range(10):
        dec.decode(frames[k], k)
    forged = _with_seq(frames[50], 0xFFFFFFF0)
    _reject(dec, forged, 50, "resync_candidate")  # after a 40-step silence (> RESYNC_STEPS)
    _reject(dec, forged, 51, "resync_candidate")
    assert dec.window.resyncs == 0
    assert all(dec.accept(frames[k], k) is not None for k in range(52, 80))
    assert dec.window.highest == enc_seq(frames[79]) and dec.window.resyncs == 0


def deck_forecast(step=3, entries=N + 5, seed=1):
    from dmpc_codegen.estimation.deck import DeckForecast
    rng = np.random.default_rng(seed)
    return DeckForecast(rng.normal(size=entries), rng.normal(size=entries),
                        rng.uniform(0, 8, entries), rng.uniform(0, 0.2, entries),
                        rng.uniform(0, 0.3, entries), rng.uniform(0, 3, entries), 0.05, True, step)


def _same_forecast(a, b):
    from dataclasses import fields
    for f in fields(a):
        assert np.array_equal(getattr(a, f.name), getattr(b, f.name)), f.name


@pytest.mark.parametrize("float32", [False, True])
def test_a_deck_forecast_travels_exactly_on_trajectories_and_states(float32):
    forecast = deck_forecast()
    message = TrajectoryMessage("usv", 3, trajectory().trajectory, deck=forecast)
    data = Encoder("usv", float32=float32).encode(message)
    assert len(data) == codec.message_size(Kind.TRAJECTORY, N, 4, float32,
                                           deck_entries=N + 5)
    received = trajectory_decoder().decode(data, step=4).message
    _same_forecast(received.deck, forecast)  # float64 whatever the payload's precision
    assert trajectory_decoder().decode(Encoder("usv").encode(trajectory()), 4).message.deck is None
    config = config_from_dict({"horizon": N})
    state = Decoder(expectation_for("uav", config, "centralized")).decode(
        Encoder("usv").encode(StateMessage("usv", 3, np.arange(4.0), forecast)), 3).message
    _same_forecast(state.deck, forecast)
    assert np.array_equal(state.state, np.arange(4.0))


def test_a_forecast_from_another_step_than_the_message_is_not_encoded():
    with pytest.raises(ValueError, match="deck forecast from step 2"):
        Encoder("usv").encode(TrajectoryMessage("usv", 3, trajectory().trajectory,
                                                deck=deck_forecast(step=2)))


def _with_deck_block(message_bytes: bytes, block: bytes) -> bytes:
    """A frame's bytes with its deck block (after the 4·(N+1) reals) replaced, resealed."""
    body = message_bytes[:-4]
    start = codec.HEADER.size + (N + 1) * 4 * 8
    return _resealed(body[:start] + block)


def test_a_bad_deck_block_is_refused_by_reason():
    enc, dec = Encoder("usv"), trajectory_decoder()
    good = enc.encode(TrajectoryMessage("usv", 3, trajectory().trajectory, deck=deck_forecast()))
    block = good[codec.HEADER.size + (N + 1) * 32:-4]
    _reject(dec, _with_deck_block(good, block[:-8]), 3, "wrong_size")  # one value short
    _reject(dec, _with_deck_block(good, block[:5]), 3, "wrong_size")  # a cut head
    values = np.frombuffer(block[codec.DECK_HEAD.size:], "<f8").copy()
    head = block[:codec.DECK_HEAD.size]
    for index, value, reason in ((0, np.nan, "non_finite"), (0, 1e6, "out_of_range"),
                                 (3 * (N + 5), -0.1, "out_of_range")):  # a negative σ_z
        bad = values.copy()
        bad[index] = value
        _reject(dec, _with_deck_block(good, head + bad.tobytes()), 3, reason)
    assert dec.decode(good, 3).message.deck is not None  # and good frames still pass


def test_a_version_3_peer_is_refused_naming_both_versions():
    body = bytearray(Encoder("usv").encode(trajectory())[:-4])
    body[2] = 3
    dec = trajectory_decoder()
    with pytest.raises(DecodeError, match="wire version 3, this agent version 4") as info:
        dec.decode(_resealed(bytes(body)), 3)
    assert info.value.reason == "version" and dec.peer_version == 3


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.data())
def test_mutated_messages_with_a_deck_forecast_are_decoded_or_rejected_cleanly(data):
    enc, dec = Encoder("usv"), trajectory_decoder()
    message = TrajectoryMessage("usv", 5, trajectory().trajectory, deck=deck_forecast(step=5))
    mutated = _mutated(data, enc.encode(message))
    try:
        packet = dec.decode(mutated, data.draw(st.integers(-5, 100)))
    except DecodeError:
        return
    deck = packet.message.deck
    if deck is not None:
        assert np.all(np.isfinite(deck.height)) and np.all(deck.sigma_height >= 0)
        assert deck.valid_from_step == packet.header.sent_step


def test_a_silence_of_exactly_resync_steps_does_not_yet_open_a_resync():
    """The window re-anchors only after more than RESYNC_STEPS steps without an admitted
    frame: at exactly RESYNC_STEPS a number far ahead is still a forgery beyond the window."""
    enc, dec = Encoder("usv"), trajectory_decoder(max_age=10**6)
    frames = [enc.encode(trajectory(start=k), sent_step=k) for k in range(10)]
    for k in range(10):
        dec.decode(frames[k], k)  # the last admitted at step 9
    far = _with_seq(frames[9], enc_seq(frames[9]) + 10 * REPLAY_WINDOW)
    _reject(dec, far, 9 + RESYNC_STEPS, "beyond_window")
    _reject(dec, far, 9 + RESYNC_STEPS + 1, "resync_candidate")
