format: aptk-world/1
name: kitchen
description: Corpus context (indoor, 22 objects). The nearest box is empty; the ball is in a far box.
environment: indoor
bounds: {min: [-1.0, -4.0], max: [8.5, 4.0]}
robot_start: {x: 0.0, y: 0.0, yaw: 0.0}
objects:
  - {id: box_1, class: box, pose: {x: 2.0, y: 1.5}}
  - {id: box_2, class: box, pose: {x: 4.0, y: -1.5}}
  - {id: ball_1, class: ball, inside: box_2, pose: {x: 0.0, y: 0.0}}
  - {id: ball_2, class: ball, pose: {x: 1.8, y: -0.5}}
  - {id: box_3, class: box, pose: {x: 5.5, y: 2.0}}
  - {id: crackers_box_1, class: crackers_box, inside: box_3, pose: {x: 0.0, y: 0.0}}
  - {id: crackers_box_2, class: crackers_box, pose: {x: 3.0, y: 2.6}}
  - {id: table_1, class: table, pose: {x: 6.0, y: -1.2}}
  - {id: mug_1, class: mug, on: table_1, pose: {x: -0.3, y: 0.0}}
  - {id: laptop_1, class: laptop, on: table_1, pose: {x: 0.2, y: 0.0}}
  - {id: chair_1, class: chair, pose: {x: 6.0, y: 0.2}}
  - {id: book_1, class: book, on: chair_1, pose: {x: 0.0, y: 0.0}}
  - {id: table_2, class: table, pose: {x: 2.0, y: 3.3}}
  - {id: bowl_1, class: bowl, on: table_2, pose: {x: -0.25, y: 0.0}}
  - {id: banana_1, class: banana, on: table_2, pose: {x: 0.1, y: 0.0}}
  - {id: can_1, class: can, on: table_2, pose: {x: 0.35, y: 0.0}}
  - {id: bucket_1, class: bucket, pose: {x: 1.5, y: -2.5}}
  - {id: apple_1, class: apple, inside: bucket_1, pose: {x: 0.0, y: 0.0}}
  - {id: bottle_1, class: bottle, pose: {x: 4.5, y: 0.5}}
  - {id: chair_2, class: chair, pose: {x: 3.0, y: -3.2}}
  - {id: drill_1, class: drill, on: chair_2, pose: {x: 0.0, y: 0.0}}
  - {id: hammer_1, class: hammer, pose: {x: 7.2, y: 2.5}}
  - {id: backpack_1, class: backpack, pose: {x: 7.4, y: -3.0}}
  - {id: plant_1, class: plant, pose: {x: 7.6, y: 0.9}}
