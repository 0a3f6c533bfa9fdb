# The paper's controlled indoor experiment (Patki et al. 2019, Sec. 5): an 8 x 8 m room, 24 objects.
# Three open boxes: the nearer one (visible from the start) holds a mug and a book but no ball; the
# one holding the ball stands behind a cabinet, out of view from the start; a third box, visible from
# the start, holds the crackers box.
format: aptk-world/1
name: indoor-controlled
description: 8 x 8 m room, 24 objects; the ball's box is hidden behind a cabinet
environment: indoor
bounds: {min: [0.0, 0.0], max: [8.0, 8.0]}
sensing_range: 4.5
robot_start: {x: 1.0, y: 4.0, yaw: 0.0}
obstacles:
  - {id: wall_south, type: wall, from: [0.0, 0.0], to: [8.0, 0.0], thickness: 0.1, height: 1.5}
  - {id: wall_east, type: wall, from: [8.0, 0.0], to: [8.0, 8.0], thickness: 0.1, height: 1.5}
  - {id: wall_north, type: wall, from: [8.0, 8.0], to: [0.0, 8.0], thickness: 0.1, height: 1.5}
  - {id: wall_west, type: wall, from: [0.0, 8.0], to: [0.0, 0.0], thickness: 0.1, height: 1.5}
  - {id: cabinet, type: box, pose: {x: 5.2, y: 6.2, yaw: 0.0}, size: [0.6, 1.2, 1.1]}
objects:
  # the nearer box: visible from the start, holds other things but no ball
  - {id: box_near, class: box, pose: {x: 3.2, y: 4.9, yaw: 0.0}, size: [0.6, 0.5, 0.3], variant: 0}
  - {id: mug_1, class: mug, inside: box_near, pose: {x: -0.12, y: 0.05}, variant: 1}
  - {id: book_1, class: book, inside: box_near, pose: {x: 0.14, y: -0.02, yaw: 0.3}, variant: 0}
  # the box with the crackers box: visible from the start
  - {id: box_crackers, class: box, pose: {x: 4.4, y: 2.9, yaw: 0.2}, size: [0.6, 0.5, 0.3], variant: 1}
  - {id: crackers_1, class: crackers_box, inside: box_crackers, pose: {x: 0.0, y: 0.0, yaw: 0.0}}
  # the box holding the ball: behind the cabinet, not visible from the start
  - {id: box_ball, class: box, pose: {x: 6.6, y: 6.9, yaw: 0.0}, size: [0.6, 0.5, 0.3], variant: 2}
  - {id: ball_1, class: ball, inside: box_ball, pose: {x: 0.0, y: 0.0}, variant: 0}
  - {id: table_1, class: table, pose: {x: 1.4, y: 6.9, yaw: 0.0}, size: [1.0, 0.6, 0.72], variant: 0}
  - {id: laptop_1, class: laptop, on: table_1, pose: {x: -0.2, y: 0.0}, variant: 0}
  - {id: bottle_1, class: bottle, on: table_1, pose: {x: 0.3, y: 0.1}, variant: 0}
  - {id: banana_1, class: banana, on: table_1, pose: {x: 0.3, y: -0.15, yaw: 0.5}, variant: 0}
  - {id: chair_1, class: chair, pose: {x: 2.5, y: 6.7, yaw: 3.14159}, variant: 0}
  - {id: chair_2, class: chair, pose: {x: 5.9, y: 7.5, yaw: -1.5708}, variant: 2}
  - {id: plant_1, class: plant, pose: {x: 0.5, y: 0.5}, variant: 0}
  - {id: barrel_1, class: barrel, pose: {x: 7.3, y: 0.8}, variant: 0}
  - {id: cone_1, class: cone, pose: {x: 5.8, y: 1.3}, variant: 0}
  - {id: bucket_1, class: bucket, pose: {x: 2.2, y: 1.4}, variant: 0}
  - {id: apple_1, class: apple, inside: bucket_1, pose: {x: 0.0, y: 0.0}, variant: 0}
  - {id: backpack_1, class: backpack, pose: {x: 7.5, y: 4.3, yaw: 3.14159}, variant: 0}
  - {id: table_2, class: table, pose: {x: 7.4, y: 2.4, yaw: 1.5708}, size: [0.8, 0.5, 0.72], variant: 1}
  - {id: drill_1, class: drill, on: table_2, pose: {x: -0.22, y: 0.05, yaw: 1.5708}, variant: 0}
  - {id: hammer_1, class: hammer, on: table_2, pose: {x: 0.05, y: -0.05, yaw: 0.2}, variant: 0}
  - {id: bowl_1, class: bowl, on: table_2, pose: {x: 0.27, y: 0.1}, variant: 0}
  - {id: can_1, class: can, pose: {x: 1.0, y: 2.6}, variant: 0}
# explores past the nearer box and ends beside the ball's box, facing it
route:
  - [2.2, 4.0]
  - [4.0, 3.95]
  - [5.4, 4.0]
  - [6.6, 4.6]
  - [6.6, 5.2]
instructions:
  - {t: 2.0, text: retrieve the ball inside the box}
  - {t: 24.0, text: pick up the crackers box inside the box}
tasks:
  - {text: retrieve the ball inside the box, behavior: retrieve, target: ball_1}
  - {text: pick up the crackers box inside the box, behavior: pickup, target: crackers_1}
