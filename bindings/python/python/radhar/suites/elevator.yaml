# The paper's elevator experiment alone: backwards into the elevator from the fixed
# start, 10 runs each of (1) no guidance, looking back over the shoulder allowed,
# (2) visual guidance, (3) haptic guidance without looking back (Table I, Fig. 11);
# and the same scenario with every driver group and policy, 3 seeds.
radhar_suite: 1
name: elevator
description: >
  The paper's elevator experiment (Table I, Fig. 11), and the elevator with every
  driver group and policy.
scenarios: [elevator]
drivers: all
policies: [none, safety_limiter, plan_assist, haptic, visual, haptic+safety_limiter]
seeds: 3
table1: {scenario: elevator, runs: 10}
report:
  moments:
    - {scenario: elevator, driver: expert, params: {look_back: false}, policy: haptic, seed: 0,
       fractions: [0.33, 0.66]}
