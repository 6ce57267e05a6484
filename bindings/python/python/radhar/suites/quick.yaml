# A smoke test of the whole benchmark in seconds: two scenarios, two drivers, two
# policies, one seed, and Table I with 2 runs per condition.
radhar_suite: 1
name: quick
description: Two scenarios, two drivers, two policies, one seed; Table I with 2 runs.
scenarios: [elevator, doorway]
drivers: [expert, starter]
policies: [none, safety_limiter]
seeds: 1
table1: {scenario: elevator, runs: 2}
report:
  moments:
    - {scenario: elevator, driver: expert, params: {look_back: false}, policy: safety_limiter, seed: 0,
       fractions: [0.5]}
