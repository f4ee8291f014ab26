"""The simulated world: what the vehicles really do and what the agents can measure.

quadrotor (UAV plant), sea (deck heave/roll/pitch), wind (mean + Dryden), sensors (fixes and a
Kalman filter on the controller's model), touchdown (outcome on the moving pad), streams (named
random streams), params (the world's parameters). Nothing here imports above the models layer.
"""
