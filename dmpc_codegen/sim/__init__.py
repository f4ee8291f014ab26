"""Closed-loop simulation: simulated link, fixed-step loop over the plants, run directory."""
