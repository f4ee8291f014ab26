"""Runs for Foxglove: MCAP recordings, the live WebSocket view, the predicted plans.

``plans`` records each agent's plan per step (``plans.npz`` in a run directory), ``channels``
turns rows and plans into Foxglove messages (well-known schemas for the 3-D scene, JSON for
the numbers), ``mcap_file`` writes them to a file and ``live`` serves them as a run happens.
"""
