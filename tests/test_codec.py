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
from dmpc_codegen.deploy.codec import (Bye, Decoder, DecodeError, Encoder, Expectation, Hello,
                                       Kind, Start, expectation_for)

N = 20


def trajectory_decoder(max_age=N):
    return Decoder(Expectation("usv", {Kind.TRAJECTORY: (N, 4)}, {Kind.TRAJECTORY: max_age}))


def trajectory(start=3, seed=0):
    return TrajectoryMessage("usv", start, np.random.default_rng(seed).normal(size=(N + 1, 4)))


def test_trajectory_round_trip_and_size():
    message = trajectory()
    data = Encoder("usv").encode(message, send_time=12.5)
    assert len(data) == codec.message_size(Kind.TRAJECTORY, N, 4) == 30 + (N + 1) * 4 * 8
    packet = trajectory_decoder().decode(data, step=5)
    assert packet.kind == Kind.TRAJECTORY and packet.sender == "usv" and packet.seq == 0
    assert packet.send_time == 12.5 and packet.iteration == 3 and packet.horizon == N
    assert np.array_equal(packet.message.trajectory, message.trajectory)
    assert packet.message.start_step == 3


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
    assert len(enc_usv.encode(StateMessage("usv", 7, np.zeros(4)))) == 30 + 32


def test_control_records_round_trip():
    enc, dec = Encoder("usv"), Decoder(Expectation("usv", {}, {}))
    assert dec.decode(enc.control(Hello(b"12345678", "cascade"))).message == Hello(b"12345678", "cascade")
    assert dec.decode(enc.control(Start(0.25))).message == Start(0.25)
    assert dec.decode(enc.control(Bye("landed"))).message == Bye("landed")


def _reject(decoder, data, step, exc):
    with pytest.raises(exc):
        decoder.decode(data, step)


def test_each_rejection_has_its_own_error_and_counter():
    enc, dec = Encoder("usv"), trajectory_decoder()
    first = enc.encode(trajectory(start=10))
    dec.decode(first, 10)
    _reject(dec, first, 10, codec.Duplicate)
    second, third = enc.encode(trajectory(start=11)), enc.encode(trajectory(start=12))
    dec.decode(third, 12)
    _reject(dec, second, 12, codec.OutOfOrder)
    _reject(dec, enc.encode(trajectory(start=0)), 40, codec.Stale)
    _reject(dec, enc.encode(trajectory(start=60)), 40, codec.FromTheFuture)
    bad = trajectory().trajectory.copy()
    bad[4, 2] = np.nan
    _reject(dec, enc.encode(TrajectoryMessage("usv", 41, bad)), 41, codec.NonFinite)
    _reject(dec, enc.encode(TrajectoryMessage("usv", 41, np.zeros((N, 4)))), 41, codec.WrongSize)
    _reject(dec, enc.encode(StateMessage("usv", 41, np.zeros(4))), 41, codec.WrongSize)
    _reject(dec, Encoder("uav").encode(trajectory(start=41)), 41, codec.UnexpectedSender)
    flipped = bytearray(enc.encode(trajectory(start=41)))
    flipped[40] ^= 0xFF
    _reject(dec, bytes(flipped), 41, codec.MalformedMessage)
    _reject(dec, b"DM\x01", 41, codec.MalformedMessage)
    body = bytearray(enc.encode(trajectory(start=41))[:-4])
    body[2] = 9  # version
    _reject(dec, bytes(body) + struct.pack("<I", zlib.crc32(body)), 41, codec.VersionMismatch)
    assert dec.counters["accepted"] == 2
    for reason in ("duplicate", "out_of_order", "stale", "future", "non_finite", "wrong_size",
                   "sender", "malformed", "version"):
        assert dec.counters[reason] >= 1, reason
    dec.decode(enc.encode(trajectory(start=41)), 41)  # still accepts good messages


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.binary(max_size=800))
def test_random_bytes_never_crash_the_decoder(data):
    dec = trajectory_decoder()
    assert dec.accept(data, 5) is None
    assert dec.rejected() == 1


def _resealed(body: bytes) -> bytes:
    return body + struct.pack("<I", zlib.crc32(body))


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.data())
def test_mutated_valid_messages_are_decoded_or_rejected_cleanly(data):
    """Valid CRC over mutated headers/payloads: every outcome is a Packet or a DecodeError."""
    enc, dec = Encoder("usv"), trajectory_decoder()
    body = bytearray(enc.encode(trajectory(start=5))[:-4])
    for _ in range(data.draw(st.integers(1, 6))):
        i = data.draw(st.integers(0, len(body) - 1))
        body[i] = data.draw(st.integers(0, 255))
    cut = data.draw(st.integers(0, len(body)))
    mutated = _resealed(bytes(body[:cut] if data.draw(st.booleans()) else body))
    try:
        packet = dec.decode(mutated, data.draw(st.integers(-5, 100)))
    except DecodeError:
        return
    traj = packet.message.trajectory
    assert traj.shape == (N + 1, 4) and np.all(np.isfinite(traj))


@settings(max_examples=200, deadline=None)
@given(st.lists(st.integers(0, 30), min_size=1, max_size=40))
def test_sequence_numbers_only_move_forward(order):
    enc = Encoder("usv")
    messages = [enc.encode(trajectory(start=0)) for _ in range(31)]
    dec = trajectory_decoder(max_age=10**6)
    accepted = [p.seq for i in order if (p := dec.accept(messages[i], 0)) is not None]
    assert accepted == sorted(set(accepted))
    assert dec.counters["accepted"] + dec.rejected() == len(order)
