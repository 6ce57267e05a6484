# Drivers whose joystick signal is distorted on its way from the hand (the driver
# parameters signal_*), each once adapting to it (its hand learns the map's inverse,
# adaptation_time 1 s) and once not (adapts: false). Not in the default suite: the
# default drivers have the identity map. Names say the map; plan_assist would take
# its level of autonomy from the name (assist.levels), so it is left out here.
radhar_suite: 1
name: signal_maps
description: >
  Drivers on distorted joysticks (a 10 degree rotation; a weak, off-centre stick with a
  dead zone; a coarse, rotated stick), adapting and not, under none and safety_limiter.
scenarios: [doorway, corridor]
drivers:
  - {name: rotated_10, group: expert, params: {signal_rotation: 0.17453}}
  - {name: rotated_10_fixed, group: expert, params: {signal_rotation: 0.17453, adapts: false}}
  # Gain 0.7, creeping forward and to the right, a dead zone of 0.1.
  - {name: weak_off_centre, group: expert,
     params: {signal_gain: [0.7, 0.7], signal_offset: [0.05, -0.1], signal_dead_zone: 0.1}}
  - {name: weak_off_centre_fixed, group: expert,
     params: {signal_gain: [0.7, 0.7], signal_offset: [0.05, -0.1], signal_dead_zone: 0.1,
              adapts: false}}
  # -15 degrees and a signal in steps of 0.1.
  - {name: coarse_rotated, group: expert, params: {signal_rotation: -0.2618, signal_step: 0.1}}
  - {name: coarse_rotated_fixed, group: expert,
     params: {signal_rotation: -0.2618, signal_step: 0.1, adapts: false}}
policies: [none, safety_limiter]
seeds: 3
