format: aptk-world/1
name: yard
description: Corpus context (outdoor, 14 objects), cones and barrels, a ball in a bucket.
environment: outdoor
bounds: {min: [-2.0, -6.0], max: [12.0, 6.0]}
robot_start: {x: 0.0, y: 0.0, yaw: 0.0}
objects:
  - {id: cone_1, class: cone, pose: {x: 3.0, y: 1.0}}
  - {id: cone_2, class: cone, pose: {x: 6.0, y: -2.0}}
  - {id: barrel_1, class: barrel, pose: {x: 5.0, y: 2.0}}
  - {id: barrel_2, class: barrel, pose: {x: 8.5, y: 0.0}}
  - {id: bucket_1, class: bucket, pose: {x: 4.0, y: -1.0}}
  - {id: ball_1, class: ball, inside: bucket_1, pose: {x: 0.0, y: 0.0}}
  - {id: box_1, class: box, pose: {x: 2.0, y: -2.0}}
  - {id: box_2, class: box, pose: {x: 7.0, y: 3.0}}
  - {id: crackers_box_1, class: crackers_box, inside: box_2, pose: {x: 0.0, y: 0.0}}
  - {id: ball_2, class: ball, pose: {x: 2.5, y: 2.2}}
  - {id: plant_1, class: plant, pose: {x: 9.0, y: -3.0}}
  - {id: backpack_1, class: backpack, pose: {x: 6.0, y: 0.3}}
  - {id: bottle_1, class: bottle, pose: {x: 3.5, y: -3.0}}
  - {id: bucket_2, class: bucket, pose: {x: 9.0, y: 2.5}}
  - {id: can_1, class: can, inside: bucket_2, pose: {x: 0.0, y: 0.0}}
