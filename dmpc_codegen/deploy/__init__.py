"""Deployment: the UAV and USV agents as two processes over a network transport.

codec (wire format) ── admission (what a receiver accepts: session, replay window, shapes,
age) ── transport (Zenoh peer-to-peer or in-memory, fault injection) ── handshake (config
check, session, start) ── log (JSON lines: writer and reader) ── runner (the agent turn of
:mod:`dmpc_codegen.turn` on the clock, over the transport) ── app (assembles one agent; its
vehicle from :mod:`dmpc_codegen.plants` or :mod:`dmpc_codegen.mavlink`) ── merge (two logs
──► one run directory) ── latency (`bench zenoh`).
"""
