# A small accessible bathroom off a 1.50 m hall: 2.00 m × 2.20 m inside, a 0.88 m clear
# door in the middle of its wall on the hall's right, a wash basin on the left wall and a
# toilet in the far right corner (its centre line 0.45 m from the side wall). The chair
# comes along the hall, turns right through the door and parks forwards beside the
# toilet, parallel to it and 5 cm from it, for a side transfer.
radhar_scenario: 1
name: bathroom
description: >
  Off a 1.50 m hall through a 0.88 m door into a 2.00 m x 2.20 m bathroom, to park beside
  the toilet for a side transfer, between it and the wash basin.
world:
  bounds: [-3.0, -2.6, 4.0, 1.5]
  walls:
    # The hall is clear in y in [0, 1.50] (its far wall is the world's edge); the
    # bathroom inside in x in [0, 2.00], y in [-2.32, -0.12]. The wall between them is
    # centred on y = -0.06; its pieces end 0.06 m short of the opening (square caps),
    # so the door is x in [0.56, 1.44].
    - {name: hall wall west of door, points: [[-3.0, -0.06], [0.50, -0.06]], thickness: 0.12}
    - {name: hall wall east of door, points: [[1.50, -0.06], [4.0, -0.06]], thickness: 0.12}
    - name: bathroom walls
      points: [[-0.06, -0.06], [-0.06, -2.38], [2.06, -2.38], [2.06, -0.06]]
      thickness: 0.12
  boxes:
    # Wall-hung basin, 0.55 m wide and 0.45 m deep, on the left (west) wall.
    - {name: wash basin, centre: [0.225, -1.30], size: [0.45, 0.55]}
    # Toilet, 0.40 m wide and 0.70 m deep from the far (south) wall.
    - {name: toilet, centre: [1.55, -1.97], size: [0.40, 0.70]}
    - {name: hall cupboard, centre: [3.0, 1.3], size: [1.0, 0.4]}
start: [-1.5, 0.75, 0.0]
goals:
  # Beside the toilet, facing the far wall: the chair (0.66 m wide) spans x in
  # [0.64, 1.30], 5 cm from the toilet's side; its front 0.17 m from the far wall.
  - {name: beside the toilet, pose: [0.97, -1.85, -1.5708], tolerance: [0.15, 0.25], direction: forward}
time_limit: 60
success: first_goal
