# paper-comms.yaml's draws (same seed and vary) with estimation.disturbance: on and
# safety.require_usv_plan: true (comm_loss_disturbance.yaml): the issue's re-run of the paper-comms
# campaign on the new code; pair it with a paper-comms run by scripts/compare_campaigns.py.
# The paper's claim as a statistic: "distributed and cascade stay safe when the link breaks,
# centralized does not". The field-test landing with one communication break, random geometry,
# USV velocity, break start and length, message loss and delay; every algorithm flies the same
# draws (paired). Run: dmpc-codegen campaign run configs/campaigns/paper-comms-disturbance.yaml \
#   --out runs/paper-comms-disturbance
base: ../scenarios/comm_loss_disturbance.yaml
algorithms: [centralized, distributed, cascade]
runs: 300
seed: 2020
vary:
  initial.usv.position: {uniform: [[-15.0, -15.0], [15.0, 15.0]]}
  usv.desired_velocity: {uniform: [[-1.5, -1.5], [1.5, 1.5]]}
  comms.dropouts[0].start_s: {uniform: [0.5, 8.0]}
  comms.dropouts[0].duration_s: {uniform: [0.5, 4.0]}
  comms.loss_probability: {uniform: [0.0, 0.3]}
  comms.delay_steps: {choice: [0, 1, 2]}
