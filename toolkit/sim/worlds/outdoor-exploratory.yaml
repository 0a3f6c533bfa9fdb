# The paper's exploratory outdoor experiment (Patki et al. 2019, Sec. 5): about 20 x 20 m, 9 objects,
# sparse. A box in view from the start holds a can but no ball; the box holding the ball lies far
# off to the left behind a rock, out of view from the start; the crackers box sits on the ground.
format: aptk-world/1
name: outdoor-exploratory
description: 20 x 20 m open area, 9 objects; the ball's box is out of view behind a rock
environment: outdoor
bounds: {min: [0.0, 0.0], max: [20.0, 20.0]}
sensing_range: 7.0
robot_start: {x: 2.0, y: 8.0, yaw: 0.0}
obstacles:
  - {id: rock_1, type: box, pose: {x: 9.0, y: 13.0, yaw: 0.4}, size: [1.4, 1.0, 1.1]}
  - {id: rock_2, type: box, pose: {x: 12.5, y: 5.0, yaw: -0.3}, size: [1.0, 1.2, 0.8]}
  - {id: rock_3, type: box, pose: {x: 16.0, y: 10.0, yaw: 0.9}, size: [0.8, 0.8, 0.6]}
objects:
  - {id: box_near, class: box, pose: {x: 6.0, y: 8.6, yaw: 0.3}, size: [0.6, 0.5, 0.3], variant: 0}
  - {id: can_1, class: can, inside: box_near, pose: {x: 0.1, y: 0.0}, variant: 2}
  - {id: box_ball, class: box, pose: {x: 10.5, y: 15.0, yaw: -0.2}, size: [0.6, 0.5, 0.3], variant: 3}
  - {id: ball_1, class: ball, inside: box_ball, pose: {x: 0.0, y: 0.0}, variant: 1}
  - {id: crackers_1, class: crackers_box, pose: {x: 14.5, y: 7.0, yaw: 1.2}}
  - {id: cone_1, class: cone, pose: {x: 8.0, y: 6.2}, variant: 0}
  - {id: barrel_1, class: barrel, pose: {x: 17.5, y: 15.5}, variant: 1}
  - {id: chair_1, class: chair, pose: {x: 4.5, y: 14.0, yaw: -0.8}, variant: 1}
  - {id: plant_1, class: plant, pose: {x: 13.0, y: 2.5}, variant: 2}
# explores ahead past the nearer box, turns left around the rock and ends beside the ball's box
route:
  - [5.0, 7.6]
  - [8.5, 8.2]
  - [10.8, 10.5]
  - [10.6, 13.3]
instructions:
  - {t: 2.0, text: retrieve the ball inside the box}
  - {t: 30.0, text: go to the crackers box}
tasks:
  - {text: retrieve the ball inside the box, behavior: retrieve, target: ball_1}
  - {text: go to the crackers box, behavior: navigate, target: crackers_1}
