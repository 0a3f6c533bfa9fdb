# Hand-written held-out world: an office with a diagonal wall, low partitions between desks, desks
# crowded with small objects, a filing cabinet row.
format: aptk-world/1
name: ood-office
description: 10 x 7 m office, a diagonal wall, low partitions, crowded desks
environment: indoor
bounds: {min: [0.0, 0.0], max: [10.0, 7.0]}
robot_start: {x: 1.2, y: 1.0, yaw: 0.5}
obstacles:
  - {id: wall_s, type: wall, from: [0.0, 0.0], to: [10.0, 0.0], thickness: 0.12, height: 1.6}
  - {id: wall_e, type: wall, from: [10.0, 0.0], to: [10.0, 4.0], thickness: 0.12, height: 1.6}
  - {id: wall_diag, type: wall, from: [10.0, 4.0], to: [7.0, 7.0], thickness: 0.12, height: 1.6}
  - {id: wall_n, type: wall, from: [7.0, 7.0], to: [0.0, 7.0], thickness: 0.12, height: 1.6}
  - {id: wall_w, type: wall, from: [0.0, 7.0], to: [0.0, 0.0], thickness: 0.12, height: 1.6}
  - {id: partition_1, type: wall, from: [3.5, 3.2], to: [3.5, 6.9], thickness: 0.06, height: 1.0}
  - {id: partition_2, type: wall, from: [6.5, 2.6], to: [6.5, 5.0], thickness: 0.06, height: 1.0}
  - {id: filing, type: box, pose: {x: 5.0, y: 0.3, yaw: 0.0}, size: [2.4, 0.45, 1.05]}
  - {id: column, type: box, pose: {x: 5.0, y: 3.5, yaw: 0.0}, size: [0.4, 0.4, 2.6]}
objects:
  - {id: desk_1, class: table, pose: {x: 1.8, y: 5.8, yaw: 0.0}, size: [1.6, 0.8, 0.74], variant: 0}
  - {id: laptop_o1, class: laptop, on: desk_1, pose: {x: -0.4, y: 0.1, yaw: 0.1}, variant: 0}
  - {id: mug_o1, class: mug, on: desk_1, pose: {x: 0.1, y: 0.2}, variant: 0}
  - {id: book_o1, class: book, on: desk_1, pose: {x: 0.45, y: 0.0, yaw: 0.4}, variant: 0}
  - {id: can_o1, class: can, on: desk_1, pose: {x: 0.65, y: 0.25}, variant: 1}
  - {id: chair_o1, class: chair, pose: {x: 1.8, y: 4.8, yaw: 1.5708}, variant: 0}
  - {id: desk_2, class: table, pose: {x: 5.0, y: 5.9, yaw: 0.0}, size: [1.2, 0.7, 0.74], variant: 1}
  - {id: laptop_o2, class: laptop, on: desk_2, pose: {x: 0.2, y: 0.0, yaw: -0.2}, variant: 3}
  - {id: bottle_o2, class: bottle, on: desk_2, pose: {x: -0.4, y: 0.15}, variant: 0}
  - {id: bowl_o2, class: bowl, on: desk_2, pose: {x: -0.35, y: -0.15}, variant: 0}
  - {id: chair_o2, class: chair, pose: {x: 5.0, y: 4.9, yaw: 1.2}, variant: 1}
  - {id: desk_3, class: table, pose: {x: 8.6, y: 1.6, yaw: 1.5708}, size: [1.4, 0.7, 0.74], variant: 2}
  - {id: drill_o3, class: drill, on: desk_3, pose: {x: 0.45, y: 0.0, yaw: 1.5708}, variant: 0}
  - {id: hammer_o3, class: hammer, on: desk_3, pose: {x: 0.0, y: 0.1, yaw: 0.3}, variant: 0}
  - {id: apple_o3, class: apple, on: desk_3, pose: {x: -0.45, y: -0.1}, variant: 0}
  - {id: chair_o3, class: chair, pose: {x: 7.6, y: 1.6, yaw: 0.0}, variant: 3}
  - {id: backpack_o, class: backpack, pose: {x: 3.0, y: 2.0, yaw: -0.4}, variant: 0}
  - {id: plant_o1, class: plant, pose: {x: 0.5, y: 3.2}, variant: 0}
  - {id: plant_o2, class: plant, pose: {x: 9.4, y: 3.5}, variant: 2}
  - {id: bucket_o, class: bucket, pose: {x: 7.5, y: 5.0}, variant: 0}
  - {id: banana_o, class: banana, inside: bucket_o, pose: {x: 0.0, y: 0.0}, variant: 0}
  - {id: box_o, class: box, pose: {x: 2.5, y: 0.5, yaw: 0.0}, size: [0.5, 0.4, 0.3], variant: 3}
  - {id: crackers_o, class: crackers_box, inside: box_o, pose: {x: 0.0, y: 0.0}, variant: 0}
  - {id: ball_o, class: ball, pose: {x: 6.0, y: 1.8}, variant: 0}
  - {id: cone_o, class: cone, pose: {x: 8.6, y: 3.3}, variant: 0}
  - {id: barrel_o, class: barrel, pose: {x: 6.9, y: 6.1}, variant: 1}
  - {id: hammer_o2, class: hammer, on: desk_2, pose: {x: 0.4, y: 0.25}, variant: 2}
  - {id: ball_o2, class: ball, pose: {x: 4.2, y: 2.2}, variant: 3}
