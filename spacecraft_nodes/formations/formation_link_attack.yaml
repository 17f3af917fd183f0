# Two spacecraft side by side in one ROS graph (spacecraft_nodes/run/formation.py): the same
# six-sensor spacecraft with secure state estimation, same seed, each in its own namespace with
# its own link, estimator and bag.  sc1's downlink carries the +5 deg roll-angle sensor attack
# from t = 20 s (sse_roll_angle_attack: the decoder is fooled and the PD controller really rolls
# the spacecraft by the bias); sc2's link is clean.  `spacecraft analyze BAG` shows the two
# summaries one above the other: sc1 rolls away toward the -5 deg bias, sc2 holds its attitude.
formation:
  name: formation_link_attack
  description: sc1 with a +5 deg roll-angle attack on its link from 20 s, sc2 clean - side by side
  seed: 4
  members:
    sc1:
      scenario: sse_roll_angle_attack
      set: {duration_s: 40.0, sensor_attacks.0.start_s: 20.0}
    sc2:
      scenario: sse_roll_angle_attack
      set: {duration_s: 40.0, sensor_attacks: []}
