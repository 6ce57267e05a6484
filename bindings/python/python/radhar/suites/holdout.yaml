# A held-out suite, to check assistance policies on situations they were not tuned on:
# three scenarios that the default suite does not contain (an L-shaped corridor, a door
# in a wall at 45° to the start heading, a small bathroom with a transfer position beside
# the toilet) and a variant of every driver group, each with one or two of the group's
# parameters moved to another plausible value (not chosen to favour any policy). Every
# assistance policy of the default suite, two seeds each; no Table I.
#
# Each variant is named after its group: plan_assist takes its level of autonomy from
# the driver's name (assist.levels), so a variant keeps its group's level and only the
# driver changes. The scenarios have no people: `ignores_people` drives here as the
# expert would.
radhar_suite: 1
name: holdout
description: >
  Held out from the default suite: an L-shaped corridor, a diagonal door and a small
  bathroom, x a parameter variant of every driver group x every assistance policy,
  two seeds.
scenarios:
  - ../scenarios/holdout/l_corridor.yaml
  - ../scenarios/holdout/diagonal_door.yaml
  - ../scenarios/holdout/bathroom.yaml
drivers:
  # An experienced but older driver: reacts later (0.2 s by default).
  - {name: expert, group: expert, params: {reaction_time: 0.35}}
  # A starter who reacts still later and brakes later still (0.45 s, 0.8 s).
  - {name: starter, group: starter, params: {reaction_time: 0.6, safety_time: 0.6}}
  # A stronger, slower tremor, in the range of parkinsonian tremor (0.25 at 5 Hz).
  - {name: tremor, group: tremor, params: {tremor_amplitude: 0.35, tremor_hz: 4.0}}
  # More frequent spasms and a higher muscle tone (0.4 /s, 400 N/m).
  - {name: spastic, group: spastic, params: {spasm_rate: 0.6, hand_stiffness: 500.0}}
  # A smaller range of motion of the hand (half the deflection by default).
  - {name: reduced_range, group: reduced_range, params: {joystick_range: 0.35}}
  # Weaker still to the left (a quarter of the deflection by default).
  - {name: no_left_turn, group: no_left_turn, params: {max_left: 0.15}}
  # Passes closer to people it does notice (0.3 m); it ignores them all the same.
  - {name: ignores_people, group: ignores_people, params: {people_margin: 0.15}}
  # A narrower attention and more frequent lapses (90°, 0.1 /s).
  - {name: inattentive, group: inattentive, params: {attention: 1.0472, lapse_rate: 0.15}}
  # A narrower field of view and a faster loss of track when backing up unseen
  # (200°, 0.05 per √m).
  - {name: no_look_back, group: no_look_back, params: {fov: 3.1416, blind_drift: 0.08}}
policies: [none, safety_limiter, plan_assist, haptic, visual, haptic+safety_limiter]
seeds: 2
