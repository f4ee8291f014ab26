# at_sea.yaml (with its touchdown push) plus the opt-in saturated descent: a deck falling
# faster than the touchdown profile lets the UAV follow is a window at the slower descent's
# later contact (README: At sea, levers). Measured against at_sea.yaml on the held-out draws
# with configs/campaigns/sea-states-at-sea-saturated.yaml.
extends: at_sea.yaml
landing:
  saturated_descent: true
