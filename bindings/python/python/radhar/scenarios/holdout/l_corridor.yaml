# An L-shaped corridor: 1.20 m wide between the wall faces (the usual minimum for a
# wheelchair user in a public building), a 90° corner to the left, and the goal 3.4 m
# past the inner corner, out of sight from the start.
radhar_scenario: 1
name: l_corridor
description: Along a 1.20 m corridor and round a 90° corner to the left, to a goal out of sight.
world:
  bounds: [-1.0, -1.0, 5.5, 6.0]
  walls:
    # Centre lines 0.06 m outside the faces (thickness 0.12): the first leg is clear in
    # y in [-0.60, 0.60], the second in x in [3.80, 5.00]; the outer corner is at
    # (5.00, -0.60), the inner one at (3.80, 0.60).
    - {name: outer wall, points: [[-1.0, -0.66], [5.06, -0.66], [5.06, 6.0]], thickness: 0.12}
    - {name: inner wall, points: [[-1.0, 0.66], [3.74, 0.66], [3.74, 6.0]], thickness: 0.12}
start: [0.0, 0.0, 0.0]
goals:
  - {name: round the corner, pose: [4.4, 4.0, 1.5708], tolerance: [0.3, 3.1416], direction: forward}
time_limit: 50
