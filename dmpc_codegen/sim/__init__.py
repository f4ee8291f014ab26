"""Closed-loop simulation: plant, simulated link, fixed-step loop, run directory."""
