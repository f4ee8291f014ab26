# at_sea.yaml with the touchdown window's distance rules (README: Wind, current and early
# breaks, "The touchdown window's distance rules"): commit only within 0.2 m of the pad with
# the distance 0.5 s ahead (its growth over the last 0.1 s) counted; committed and above
# abort_below_m, beyond 0.3 m hold the height until back within 0.2 m. Not what to fly: on
# wind-10-at-sea's draws it lands within 0.3 m as the issue asks, but waits into gusts the
# vehicle cannot hold its position in (configs/campaigns/wind-10-at-sea-centred.yaml).
# It extends at_sea.yaml, touchdown push included; flown both before and with the push: the same
# picture within a run or two (README).
extends: at_sea.yaml
landing:
  commit_distance_m: 0.2
  go_around_distance_m: 0.3
  off_centre: hold
  distance_lead_s: 0.5
