# The quadrotor + RTK world with a USV that has measured its deck for 30 s when the run starts
# (world.sensors.deck.history_s): with landing.deck: predicted its forecast has converged by the
# UAV's approach instead of warming up during it (landing.deck_predictor.warmup_s, 20 s).
# Nothing changes with landing.deck: fixed (the deck sensor is only read to predict).
extends: calm_quadrotor_rtk.yaml
world:
  sensors:
    deck:
      history_s: 30.0
