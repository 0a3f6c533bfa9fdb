# Hand-written held-out world: a long 14 x 3 m corridor with two alcoves, low benches and a tall
# locker bank along the walls; objects stand along both sides.
format: aptk-world/1
name: ood-corridor
description: 14 x 3 m corridor with two alcoves, lockers and benches
environment: indoor
bounds: {min: [0.0, 0.0], max: [14.0, 4.5]}
robot_start: {x: 1.0, y: 1.5, yaw: 0.0}
obstacles:
  - {id: wall_s, type: wall, from: [0.0, 0.0], to: [14.0, 0.0], thickness: 0.1, height: 2.5}
  - {id: wall_n1, type: wall, from: [0.0, 3.0], to: [4.0, 3.0], thickness: 0.1, height: 2.5}
  - {id: alcove1_w, type: wall, from: [4.0, 3.0], to: [4.0, 4.5], thickness: 0.1, height: 2.5}
  - {id: alcove1_n, type: wall, from: [4.0, 4.5], to: [6.5, 4.5], thickness: 0.1, height: 2.5}
  - {id: alcove1_e, type: wall, from: [6.5, 4.5], to: [6.5, 3.0], thickness: 0.1, height: 2.5}
  - {id: wall_n2, type: wall, from: [6.5, 3.0], to: [9.5, 3.0], thickness: 0.1, height: 2.5}
  - {id: alcove2_w, type: wall, from: [9.5, 3.0], to: [9.5, 4.5], thickness: 0.1, height: 2.5}
  - {id: alcove2_n, type: wall, from: [9.5, 4.5], to: [12.0, 4.5], thickness: 0.1, height: 2.5}
  - {id: alcove2_e, type: wall, from: [12.0, 4.5], to: [12.0, 3.0], thickness: 0.1, height: 2.5}
  - {id: wall_n3, type: wall, from: [12.0, 3.0], to: [14.0, 3.0], thickness: 0.1, height: 2.5}
  - {id: wall_w, type: wall, from: [0.0, 0.0], to: [0.0, 3.0], thickness: 0.1, height: 2.5}
  - {id: wall_e, type: wall, from: [14.0, 0.0], to: [14.0, 3.0], thickness: 0.1, height: 2.5}
  - {id: lockers, type: box, pose: {x: 7.5, y: 0.3, yaw: 0.0}, size: [3.0, 0.45, 1.95]}
  - {id: bench_1, type: box, pose: {x: 2.5, y: 0.3, yaw: 0.0}, size: [1.6, 0.4, 0.45]}
  - {id: bench_2, type: box, pose: {x: 12.0, y: 0.3, yaw: 0.0}, size: [1.6, 0.4, 0.45]}
objects:
  - {id: plant_c, class: plant, pose: {x: 0.5, y: 2.5}, variant: 1}
  - {id: bucket_c, class: bucket, pose: {x: 3.5, y: 2.6}, variant: 2}
  - {id: apple_c, class: apple, inside: bucket_c, pose: {x: 0.0, y: 0.0}, variant: 2}
  - {id: table_c, class: table, pose: {x: 5.25, y: 3.9, yaw: 0.0}, size: [1.2, 0.6, 0.72], variant: 1}
  - {id: bowl_c, class: bowl, on: table_c, pose: {x: -0.35, y: 0.0}, variant: 2}
  - {id: banana_c, class: banana, on: table_c, pose: {x: 0.05, y: 0.05, yaw: 0.4}, variant: 2}
  - {id: bottle_c, class: bottle, on: table_c, pose: {x: 0.4, y: -0.05}, variant: 3}
  - {id: chair_c, class: chair, pose: {x: 10.7, y: 3.9, yaw: -1.5708}, variant: 2}
  - {id: backpack_c, class: backpack, on: chair_c, pose: {x: 0.0, y: 0.0, yaw: 0.0}, variant: 3}
  - {id: barrel_c, class: barrel, pose: {x: 13.4, y: 2.4}, variant: 1}
  - {id: cone_c1, class: cone, pose: {x: 9.0, y: 2.6}, variant: 2}
  - {id: cone_c2, class: cone, pose: {x: 5.0, y: 0.5}, variant: 3}
  - {id: box_c, class: box, pose: {x: 10.0, y: 0.5, yaw: 0.0}, size: [0.5, 0.4, 0.3], variant: 1}
  - {id: crackers_c, class: crackers_box, inside: box_c, pose: {x: -0.1, y: 0.0}, variant: 2}
  - {id: mug_c, class: mug, inside: box_c, pose: {x: 0.12, y: 0.0}, variant: 2}
  - {id: laptop_c, class: laptop, pose: {x: 2.6, y: 0.9, yaw: 0.0}, variant: 2}
  - {id: drill_c, class: drill, pose: {x: 11.6, y: 2.0, yaw: 2.5}, variant: 2}
  - {id: hammer_c, class: hammer, pose: {x: 6.8, y: 1.8, yaw: 0.5}, variant: 2}
  - {id: book_c, class: book, pose: {x: 8.2, y: 2.2, yaw: 1.0}, variant: 1}
  - {id: ball_c, class: ball, pose: {x: 12.8, y: 1.2}, variant: 2}
  - {id: can_c, class: can, pose: {x: 4.5, y: 1.6}, variant: 3}
  - {id: ball_c2, class: ball, pose: {x: 1.8, y: 2.2}, variant: 0}
  - {id: can_c2, class: can, pose: {x: 13.3, y: 0.7}, variant: 0}
