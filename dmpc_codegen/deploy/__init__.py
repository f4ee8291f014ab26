"""Deployment: the UAV and USV agents as two processes over a network transport.

codec (wire format) ── transport (Zenoh peer-to-peer, fault injection) ── vehicle (state in,
command out; simulated plant or a real autopilot bridge) ── guard (UAV: no descent on a stale
plan) ── runner (real-time loop, handshake, log) ── merge (two logs ──► one run directory).
"""
