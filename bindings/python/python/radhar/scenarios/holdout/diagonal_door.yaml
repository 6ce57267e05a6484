# A door of 0.90 m in a wall set at 45° to the chair's start heading (as in a hall that
# meets a room at an angle): the door is straight ahead, but seen along the start heading
# the opening is only about 0.55 m wide, so the chair has to swing out and come round to
# pass it squarely (a right turn of 45°), into the room behind.
radhar_scenario: 1
name: diagonal_door
description: Through a 0.90 m door in a wall at 45° to the start heading, into the room behind.
world:
  bounds: [-1.5, -4.0, 7.0, 3.0]
  walls:
    # The wall runs along x - y = 3 (direction 45°). The door's centre is (3.0, 0.0);
    # each wall end lies 0.51 m from it along the wall, so with the square caps
    # (thickness / 2 = 0.06) the opening is 0.90 m along the wall.
    - {name: wall right of door, points: [[-1.0, -4.0], [2.6394, -0.3606]], thickness: 0.12}
    - {name: wall left of door, points: [[3.3606, 0.3606], [6.0, 3.0]], thickness: 0.12}
  boxes:
    - {name: shelf, centre: [-0.6, 2.6], size: [1.2, 0.4]}
    - {name: table, centre: [5.9, -2.9], size: [1.2, 0.8]}
  circles:
    - {name: bin, centre: [1.2, -1.6], radius: 0.18}
start: [0.0, 0.0, 0.0]
goals:
  # 1.7 m behind the door's centre along the wall's normal (heading -45°).
  - {name: in the room, pose: [4.2, -1.2, -0.7854], tolerance: [0.3, 3.1416], direction: forward}
time_limit: 45
