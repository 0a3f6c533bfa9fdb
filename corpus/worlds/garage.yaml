format: aptk-world/1
name: garage
description: Corpus context (indoor, 18 objects), three boxes holding a drill, a hammer and a ball; box_4 and ball_3 are the far pair that contexts mark as hypothesized.
environment: indoor
bounds: {min: [-1.0, -4.0], max: [10.0, 4.0]}
robot_start: {x: 0.0, y: 0.0, yaw: 0.0}
objects:
  - {id: box_1, class: box, pose: {x: 2.0, y: 1.0}}
  - {id: drill_1, class: drill, inside: box_1, pose: {x: 0.0, y: 0.0}}
  - {id: box_2, class: box, pose: {x: 2.0, y: -1.0}}
  - {id: hammer_1, class: hammer, inside: box_2, pose: {x: 0.0, y: 0.0}}
  - {id: box_3, class: box, pose: {x: 4.5, y: 0.0}}
  - {id: ball_1, class: ball, inside: box_3, pose: {x: 0.0, y: 0.0}}
  - {id: table_1, class: table, pose: {x: 6.0, y: 2.5}}
  - {id: ball_2, class: ball, on: table_1, pose: {x: -0.3, y: 0.0}}
  - {id: crackers_box_1, class: crackers_box, on: table_1, pose: {x: 0.2, y: 0.0}}
  - {id: bucket_1, class: bucket, pose: {x: 5.0, y: -2.0}}
  - {id: can_1, class: can, inside: bucket_1, pose: {x: 0.0, y: 0.0}}
  - {id: barrel_1, class: barrel, pose: {x: 8.0, y: -1.0}}
  - {id: cone_1, class: cone, pose: {x: 3.5, y: 2.8}}
  - {id: cone_2, class: cone, pose: {x: 7.0, y: 0.5}}
  - {id: backpack_1, class: backpack, pose: {x: 1.5, y: -3.0}}
  - {id: chair_1, class: chair, pose: {x: 8.5, y: 2.5}}
  - {id: box_4, class: box, pose: {x: 9.0, y: -3.0}}
  - {id: ball_3, class: ball, inside: box_4, pose: {x: 0.0, y: 0.0}}
  - {id: bowl_1, class: bowl, on: chair_1, pose: {x: 0.0, y: 0.0}}
