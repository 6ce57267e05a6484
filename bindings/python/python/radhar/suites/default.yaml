# The default suite of `radhar bench`: every built-in scenario, every driver group and
# every assistance policy, two seeds each (so that the whole benchmark, Table I and the
# report included, finishes within 5 minutes on 2 cores; `radhar bench --seeds N` runs
# more), and the paper's elevator experiment (Table I: 10 runs of each of its three
# conditions).
radhar_suite: 1
name: default
description: >
  Every built-in scenario x every driver group x every assistance policy, and the
  paper's elevator experiment (Table I).
scenarios: all
drivers: all
policies: [none, safety_limiter, plan_assist, haptic, visual, haptic+safety_limiter]
seeds: 2
table1: {scenario: elevator, runs: 10}
report:
  moments:
    # Table I's type 3 run, seed 0: the haptic force field and the posterior over the
    # plans a third and two thirds of the way into the elevator.
    - {scenario: elevator, driver: expert, params: {look_back: false}, policy: haptic, seed: 0,
       fractions: [0.33, 0.66]}
