format: aptk-world/1
name: office
description: Corpus context (indoor, 19 objects), two tables with things on them, chairs either side.
environment: indoor
bounds: {min: [-1.0, -4.0], max: [9.0, 4.0]}
robot_start: {x: 0.0, y: 0.0, yaw: 0.0}
objects:
  - {id: table_1, class: table, pose: {x: 3.0, y: 0.0}}
  - {id: laptop_1, class: laptop, on: table_1, pose: {x: -0.3, y: 0.0}}
  - {id: book_1, class: book, on: table_1, pose: {x: 0.05, y: 0.0}}
  - {id: mug_1, class: mug, on: table_1, pose: {x: 0.35, y: 0.0}}
  - {id: chair_1, class: chair, pose: {x: 3.0, y: 1.0}}
  - {id: backpack_1, class: backpack, on: chair_1, pose: {x: 0.0, y: 0.0}}
  - {id: chair_2, class: chair, pose: {x: 3.0, y: -1.0}}
  - {id: plant_1, class: plant, pose: {x: 5.0, y: 2.2}}
  - {id: box_1, class: box, pose: {x: 2.0, y: -2.5}}
  - {id: book_2, class: book, inside: box_1, pose: {x: 0.0, y: 0.0}}
  - {id: bucket_1, class: bucket, pose: {x: 5.0, y: -2.0}}
  - {id: bottle_1, class: bottle, inside: bucket_1, pose: {x: 0.0, y: 0.0}}
  - {id: table_2, class: table, pose: {x: 6.5, y: 0.0}}
  - {id: drill_1, class: drill, on: table_2, pose: {x: -0.3, y: 0.0}}
  - {id: hammer_1, class: hammer, on: table_2, pose: {x: 0.05, y: 0.15}}
  - {id: banana_1, class: banana, on: table_2, pose: {x: 0.3, y: -0.15}}
  - {id: cone_1, class: cone, pose: {x: 1.5, y: 2.5}}
  - {id: barrel_1, class: barrel, pose: {x: 7.5, y: -2.8}}
  - {id: can_1, class: can, pose: {x: 4.5, y: 0.9}}
  - {id: apple_1, class: apple, on: table_2, pose: {x: 0.3, y: 0.15}}
