# Sea state 3 (H_s 0.9 m, T_p 4 s) with the deck predicted (landing.deck: predicted): the USV
# has measured its deck for 30 s when the run starts (world.sensors.deck.history_s), so its
# forecast has converged (landing.deck_predictor.warmup_s) before the UAV's approach. The
# world the deployed pair flies in the README's "Deployed deck landing".
extends: sea_state_3.yaml
landing:
  deck: predicted
world:
  sensors:
    deck:
      history_s: 30.0
