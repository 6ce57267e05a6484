# The default suite on the WHILL Model CR (radhar.sim.chair_preset("whill_model_cr")):
# its measured body box, drive-axle position and top speed, the rest our choice (see
# the README's chair section). Everything else is the default suite's.
radhar_suite: 1
name: whill_model_cr
description: >
  The default suite (every built-in scenario x every driver group x every assistance
  policy, and Table I) on the WHILL Model CR chair preset.
scenarios: all
drivers: all
policies: [none, safety_limiter, plan_assist, haptic, visual, haptic+safety_limiter]
seeds: 2
config: {chair: whill_model_cr}
table1: {scenario: elevator, runs: 10}
report:
  moments:
    - {scenario: elevator, driver: expert, params: {look_back: false}, policy: haptic, seed: 0,
       fractions: [0.33, 0.66]}
