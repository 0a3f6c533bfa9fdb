# Hand-written held-out world: a kitchen with two angled corners, a long counter block and an island,
# a dining table and chairs, the food and tableware classes on the surfaces.
format: aptk-world/1
name: ood-kitchen
description: 9 x 8 m kitchen with angled corners, counter, island, dining table
environment: indoor
bounds: {min: [0.0, 0.0], max: [9.0, 8.0]}
robot_start: {x: 4.5, y: 1.0, yaw: 1.5708}
obstacles:
  - {id: wall_s, type: wall, from: [1.5, 0.0], to: [7.5, 0.0], thickness: 0.1, height: 1.4}
  - {id: corner_se, type: wall, from: [7.5, 0.0], to: [9.0, 1.5], thickness: 0.1, height: 1.4}
  - {id: wall_e, type: wall, from: [9.0, 1.5], to: [9.0, 8.0], thickness: 0.1, height: 1.4}
  - {id: wall_n, type: wall, from: [9.0, 8.0], to: [1.5, 8.0], thickness: 0.1, height: 1.4}
  - {id: corner_nw, type: wall, from: [1.5, 8.0], to: [0.0, 6.5], thickness: 0.1, height: 1.4}
  - {id: wall_w, type: wall, from: [0.0, 6.5], to: [0.0, 1.5], thickness: 0.1, height: 1.4}
  - {id: corner_sw, type: wall, from: [0.0, 1.5], to: [1.5, 0.0], thickness: 0.1, height: 1.4}
  - {id: counter, type: box, pose: {x: 8.6, y: 4.8, yaw: 0.0}, size: [0.6, 4.0, 0.92]}
  - {id: island, type: box, pose: {x: 5.5, y: 4.5, yaw: 0.0}, size: [1.8, 0.9, 0.92]}
  - {id: fridge, type: box, pose: {x: 8.55, y: 7.4, yaw: 0.0}, size: [0.7, 0.7, 1.85]}
objects:
  - {id: table_k, class: table, pose: {x: 2.2, y: 4.5, yaw: 1.5708}, size: [1.3, 0.9, 0.76], variant: 3}
  - {id: bowl_k1, class: bowl, on: table_k, pose: {x: -0.35, y: 0.2}, variant: 0}
  - {id: apple_k1, class: apple, on: table_k, pose: {x: 0.0, y: -0.2}, variant: 1}
  - {id: banana_k1, class: banana, on: table_k, pose: {x: 0.35, y: 0.2, yaw: 0.8}, variant: 1}
  - {id: mug_k1, class: mug, on: table_k, pose: {x: 0.4, y: -0.25}, variant: 3}
  - {id: chair_k1, class: chair, pose: {x: 3.2, y: 4.2, yaw: 3.14159}, variant: 0}
  - {id: chair_k2, class: chair, pose: {x: 1.2, y: 4.8, yaw: 0.0}, variant: 2}
  - {id: chair_k3, class: chair, pose: {x: 2.2, y: 3.2, yaw: 1.5708}, variant: 3}
  - {id: bucket_k, class: bucket, pose: {x: 7.2, y: 1.2}, variant: 3}
  - {id: can_k, class: can, inside: bucket_k, pose: {x: 0.05, y: 0.0}, variant: 0}
  - {id: box_k, class: box, pose: {x: 6.3, y: 7.2, yaw: 0.0}, size: [0.55, 0.45, 0.3], variant: 1}
  - {id: bottle_k, class: bottle, inside: box_k, pose: {x: -0.15, y: 0.0}, variant: 0}
  - {id: apple_k2, class: apple, inside: box_k, pose: {x: 0.12, y: 0.05}, variant: 2}
  - {id: bowl_k2, class: bowl, pose: {x: 4.0, y: 6.5}, variant: 3}
  - {id: crackers_k, class: crackers_box, pose: {x: 6.6, y: 2.6, yaw: 1.2}, variant: 0}
  - {id: plant_k, class: plant, pose: {x: 0.9, y: 6.2}, variant: 3}
  - {id: backpack_k, class: backpack, pose: {x: 3.6, y: 7.4, yaw: 3.0}, variant: 1}
  - {id: laptop_k, class: laptop, pose: {x: 1.5, y: 2.0, yaw: 0.7}, variant: 0}
  - {id: banana_k2, class: banana, pose: {x: 5.0, y: 2.4, yaw: 0.3}, variant: 3}
  - {id: book_k, class: book, pose: {x: 7.3, y: 5.6, yaw: 0.4}, variant: 0}
  - {id: cone_k, class: cone, pose: {x: 4.8, y: 7.3}, variant: 1}
  - {id: ball_k, class: ball, pose: {x: 3.3, y: 1.5}, variant: 3}
  - {id: drill_k, class: drill, pose: {x: 7.6, y: 3.4, yaw: 1.0}, variant: 3}
  - {id: hammer_k, class: hammer, pose: {x: 5.6, y: 5.5, yaw: 0.2}, variant: 2}
  - {id: barrel_k, class: barrel, pose: {x: 6.1, y: 0.9}, variant: 2}
  - {id: ball_k2, class: ball, pose: {x: 6.5, y: 6.0}, variant: 1}
  - {id: can_k2, class: can, pose: {x: 4.2, y: 3.0}, variant: 2}
  - {id: hammer_k2, class: hammer, on: table_k, pose: {x: -0.4, y: -0.25, yaw: 0.3}, variant: 0}
