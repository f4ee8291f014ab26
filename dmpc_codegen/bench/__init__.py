"""Benchmarks (tables printed by ``dmpc-codegen bench ...``)."""
