# comm_loss.yaml with the offset-free disturbance estimate on and no descent on an assumed
# boat (safety.require_usv_plan): the base of paper-comms-disturbance.yaml, the paper-comms
# draws flown on the wind campaign's control settings.
extends: comm_loss.yaml
estimation:
  disturbance: "on"
  disturbance_sigma_mps2: 1.2
safety:
  require_usv_plan: true
