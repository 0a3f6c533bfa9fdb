# Hand-written held-out world: a 9 x 9 m storage room crowded with crates and pallets of many sizes
# (box obstacles from 0.3 m to 1.6 m tall), objects packed between them.
format: aptk-world/1
name: ood-storage
description: 9 x 9 m storage room, twelve crates of assorted sizes, dense clutter
environment: indoor
bounds: {min: [0.0, 0.0], max: [9.0, 9.0]}
robot_start: {x: 4.5, y: 1.2, yaw: 1.5708}
obstacles:
  - {id: wall_s, type: wall, from: [0.0, 0.0], to: [9.0, 0.0], thickness: 0.2, height: 1.8}
  - {id: wall_e, type: wall, from: [9.0, 0.0], to: [9.0, 9.0], thickness: 0.2, height: 1.8}
  - {id: wall_n, type: wall, from: [9.0, 9.0], to: [0.0, 9.0], thickness: 0.2, height: 1.8}
  - {id: wall_w, type: wall, from: [0.0, 9.0], to: [0.0, 0.0], thickness: 0.2, height: 1.8}
  - {id: crate_1, type: box, pose: {x: 1.0, y: 1.0, yaw: 0.0}, size: [1.2, 1.0, 0.6]}
  - {id: crate_2, type: box, pose: {x: 1.0, y: 2.3, yaw: 0.1}, size: [0.8, 0.8, 1.2]}
  - {id: crate_3, type: box, pose: {x: 7.9, y: 1.0, yaw: 0.0}, size: [1.4, 1.2, 1.6]}
  - {id: crate_4, type: box, pose: {x: 4.5, y: 4.5, yaw: 0.785}, size: [1.0, 1.0, 1.0]}
  - {id: crate_5, type: box, pose: {x: 2.2, y: 7.8, yaw: 0.0}, size: [0.4, 0.4, 0.35]}
  - {id: crate_6, type: box, pose: {x: 3.0, y: 7.9, yaw: 0.3}, size: [0.5, 0.5, 0.5]}
  - {id: crate_7, type: box, pose: {x: 7.9, y: 7.6, yaw: 0.0}, size: [1.4, 2.0, 0.9]}
  - {id: crate_8, type: box, pose: {x: 8.3, y: 4.6, yaw: 0.0}, size: [0.6, 1.6, 1.3]}
  - {id: crate_9, type: box, pose: {x: 0.6, y: 5.5, yaw: 0.0}, size: [0.7, 1.2, 0.45]}
  - {id: crate_10, type: box, pose: {x: 5.8, y: 8.3, yaw: 0.0}, size: [1.0, 0.6, 0.7]}
  - {id: pallet_1, type: box, pose: {x: 6.5, y: 2.6, yaw: 0.2}, size: [1.2, 0.8, 0.15]}
  - {id: pallet_2, type: box, pose: {x: 2.6, y: 4.2, yaw: -0.3}, size: [1.2, 0.8, 0.15]}
objects:
  - {id: box_s1, class: box, pose: {x: 3.0, y: 2.4, yaw: 0.0}, size: [0.6, 0.45, 0.35], variant: 0}
  - {id: hammer_s, class: hammer, inside: box_s1, pose: {x: 0.0, y: 0.05}, variant: 3}
  - {id: book_s, class: book, inside: box_s1, pose: {x: -0.1, y: -0.05, yaw: 1.5708}, variant: 3}
  - {id: box_s2, class: box, pose: {x: 6.2, y: 5.6, yaw: 0.6}, size: [0.45, 0.35, 0.25], variant: 2}
  - {id: can_s, class: can, inside: box_s2, pose: {x: 0.0, y: 0.0}, variant: 1}
  - {id: box_s3, class: box, pose: {x: 4.3, y: 7.4, yaw: -0.2}, size: [0.7, 0.55, 0.45], variant: 1}
  - {id: drill_s, class: drill, inside: box_s3, pose: {x: 0.1, y: 0.0}, variant: 3}
  - {id: bottle_s, class: bottle, inside: box_s3, pose: {x: -0.2, y: 0.1}, variant: 1}
  - {id: barrel_s1, class: barrel, pose: {x: 2.4, y: 6.2}, variant: 3}
  - {id: barrel_s2, class: barrel, pose: {x: 7.0, y: 3.8}, variant: 0}
  - {id: bucket_s, class: bucket, pose: {x: 5.4, y: 1.6}, variant: 3}
  - {id: ball_s, class: ball, inside: bucket_s, pose: {x: 0.0, y: 0.0}, variant: 3}
  - {id: cone_s, class: cone, pose: {x: 1.9, y: 3.5}, variant: 0}
  - {id: backpack_s, class: backpack, pose: {x: 6.0, y: 7.2, yaw: 0.5}, variant: 1}
  - {id: plant_s, class: plant, pose: {x: 8.4, y: 6.0}, variant: 3}
  - {id: chair_s, class: chair, pose: {x: 3.5, y: 5.6, yaw: 0.7}, variant: 0}
  - {id: laptop_s, class: laptop, pose: {x: 5.5, y: 3.3, yaw: 2.2}, variant: 3}
  - {id: crackers_s, class: crackers_box, pose: {x: 7.0, y: 6.2, yaw: 0.3}, variant: 3}
  - {id: mug_s, class: mug, pose: {x: 1.6, y: 4.8}, variant: 1}
  - {id: bowl_s, class: bowl, pose: {x: 5.0, y: 6.3}, variant: 3}
  - {id: table_s, class: table, pose: {x: 1.2, y: 7.6, yaw: 1.5708}, size: [1.0, 0.6, 0.7], variant: 3}
  - {id: banana_s, class: banana, on: table_s, pose: {x: 0.2, y: 0.0, yaw: 1.0}, variant: 3}
  - {id: apple_s, class: apple, on: table_s, pose: {x: -0.2, y: 0.1}, variant: 3}
  - {id: ball_s2, class: ball, pose: {x: 3.8, y: 3.3}, variant: 1}
  - {id: can_s2, class: can, pose: {x: 7.5, y: 5.3}, variant: 3}
  - {id: hammer_s2, class: hammer, pose: {x: 4.0, y: 6.3, yaw: 0.9}, variant: 1}
