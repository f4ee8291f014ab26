# Fig. 7: the nominal landing with a 2.5 s communication break starting 4 s in;
# nothing is delivered either way during the break.
extends: nominal.yaml
comms:
  dropouts:
    - {start_s: 4.0, duration_s: 2.5}
