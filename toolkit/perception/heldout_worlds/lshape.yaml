# Hand-written held-out world (not from the scene generator): an L-shaped room with tall walls, a tall
# narrow cabinet, a long low sideboard and a shelf unit; the looks are in manifest.yaml.
format: aptk-world/1
name: ood-lshape
description: L-shaped 10 x 8 m room, tall walls, three cabinets of other sizes
environment: indoor
bounds: {min: [0.0, 0.0], max: [10.0, 8.0]}
robot_start: {x: 1.5, y: 1.5, yaw: 0.0}
obstacles:
  - {id: wall_s, type: wall, from: [0.0, 0.0], to: [10.0, 0.0], thickness: 0.15, height: 2.2}
  - {id: wall_e, type: wall, from: [10.0, 0.0], to: [10.0, 4.0], thickness: 0.15, height: 2.2}
  - {id: wall_inner_h, type: wall, from: [10.0, 4.0], to: [5.0, 4.0], thickness: 0.15, height: 2.2}
  - {id: wall_inner_v, type: wall, from: [5.0, 4.0], to: [5.0, 8.0], thickness: 0.15, height: 2.2}
  - {id: wall_n, type: wall, from: [5.0, 8.0], to: [0.0, 8.0], thickness: 0.15, height: 2.2}
  - {id: wall_w, type: wall, from: [0.0, 8.0], to: [0.0, 0.0], thickness: 0.15, height: 2.2}
  - {id: tall_cabinet, type: box, pose: {x: 0.35, y: 4.0, yaw: 0.0}, size: [0.45, 0.8, 1.9]}
  - {id: sideboard, type: box, pose: {x: 7.5, y: 0.4, yaw: 0.0}, size: [2.2, 0.5, 0.8]}
  - {id: shelf, type: box, pose: {x: 4.6, y: 6.5, yaw: 0.0}, size: [0.5, 1.4, 1.4]}
objects:
  - {id: table_a, class: table, pose: {x: 2.5, y: 6.5, yaw: 0.0}, size: [1.4, 0.7, 0.75], variant: 2}
  - {id: mug_a, class: mug, on: table_a, pose: {x: -0.45, y: 0.1}, variant: 3}
  - {id: laptop_a, class: laptop, on: table_a, pose: {x: 0.0, y: 0.0, yaw: 0.2}, variant: 1}
  - {id: apple_a, class: apple, on: table_a, pose: {x: 0.5, y: -0.15}, variant: 1}
  - {id: chair_a, class: chair, pose: {x: 2.3, y: 5.5, yaw: 1.5708}, variant: 1}
  - {id: chair_b, class: chair, pose: {x: 3.6, y: 6.6, yaw: 3.14159}, variant: 3}
  - {id: barrel_a, class: barrel, pose: {x: 9.3, y: 3.3}, variant: 2}
  - {id: box_a, class: box, pose: {x: 6.2, y: 2.2, yaw: 0.4}, size: [0.7, 0.5, 0.4], variant: 3}
  - {id: ball_a, class: ball, inside: box_a, pose: {x: -0.15, y: 0.0}, variant: 1}
  - {id: can_a, class: can, inside: box_a, pose: {x: 0.18, y: 0.05}, variant: 2}
  - {id: bucket_a, class: bucket, pose: {x: 8.6, y: 2.0}, variant: 1}
  - {id: drill_a, class: drill, inside: bucket_a, pose: {x: 0.0, y: 0.0}, variant: 1}
  - {id: plant_a, class: plant, pose: {x: 0.6, y: 7.3}, variant: 2}
  - {id: backpack_a, class: backpack, pose: {x: 4.2, y: 1.0, yaw: 2.0}, variant: 2}
  - {id: cone_a, class: cone, pose: {x: 9.4, y: 0.9}, variant: 1}
  - {id: bottle_a, class: bottle, pose: {x: 3.0, y: 3.0}, variant: 2}
  - {id: crackers_a, class: crackers_box, pose: {x: 1.4, y: 3.2, yaw: 0.8}, variant: 1}
  - {id: book_a, class: book, pose: {x: 7.0, y: 3.3, yaw: 0.3}, variant: 2}
  - {id: bowl_a, class: bowl, pose: {x: 5.6, y: 1.0}, variant: 1}
  - {id: hammer_a, class: hammer, pose: {x: 2.2, y: 2.3, yaw: 1.0}, variant: 1}
  - {id: banana_a, class: banana, pose: {x: 3.9, y: 2.2, yaw: -0.6}, variant: 1}
  - {id: ball_a2, class: ball, pose: {x: 8.0, y: 2.8}, variant: 3}
  - {id: can_a2, class: can, on: table_a, pose: {x: 0.5, y: 0.2}, variant: 1}
