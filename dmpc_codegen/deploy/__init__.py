"""Deployment: the UAV and USV agents as two processes over a network transport.

codec (wire format) ── admission (what a receiver accepts: session, replay window, shapes,
age) ── transport (Zenoh peer-to-peer, fault injection) ── vehicle (state in, command out;
simulated plant or a real autopilot bridge) ── handshake (config check, session, start) ──
log (JSON lines) ── runner (real-time loop) ── app (assembles one agent) ── merge (two logs
──► one run directory) ── latency (`bench zenoh`).
"""
