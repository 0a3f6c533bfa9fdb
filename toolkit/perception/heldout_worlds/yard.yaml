# Hand-written held-out world: an outdoor yard on sand, boulders from knee-high to 2 m, a long low
# fence and a shed wall; objects scattered between them.
format: aptk-world/1
name: ood-yard
description: 16 x 12 m sandy yard, boulders of many sizes, a fence and a shed wall
environment: outdoor
bounds: {min: [0.0, 0.0], max: [16.0, 12.0]}
robot_start: {x: 2.0, y: 2.0, yaw: 0.6}
obstacles:
  - {id: fence, type: wall, from: [0.5, 11.5], to: [15.5, 11.5], thickness: 0.08, height: 0.9}
  - {id: shed, type: wall, from: [15.5, 1.0], to: [15.5, 8.0], thickness: 0.3, height: 2.6}
  - {id: boulder_1, type: box, pose: {x: 5.0, y: 5.0, yaw: 0.4}, size: [1.6, 1.2, 1.0]}
  - {id: boulder_2, type: box, pose: {x: 10.5, y: 3.0, yaw: 1.1}, size: [2.2, 1.6, 2.0]}
  - {id: boulder_3, type: box, pose: {x: 8.0, y: 9.0, yaw: 0.2}, size: [0.6, 0.5, 0.4]}
  - {id: boulder_4, type: box, pose: {x: 13.0, y: 8.5, yaw: 0.7}, size: [1.0, 0.9, 0.7]}
  - {id: boulder_5, type: box, pose: {x: 2.5, y: 9.0, yaw: 0.0}, size: [0.4, 0.4, 0.3]}
objects:
  - {id: cone_y1, class: cone, pose: {x: 4.0, y: 2.5}, variant: 2}
  - {id: cone_y2, class: cone, pose: {x: 7.5, y: 6.8}, variant: 1}
  - {id: cone_y3, class: cone, pose: {x: 12.5, y: 5.5}, variant: 3}
  - {id: barrel_y1, class: barrel, pose: {x: 14.5, y: 2.0}, variant: 1}
  - {id: barrel_y2, class: barrel, pose: {x: 6.5, y: 3.0}, variant: 3}
  - {id: bucket_y, class: bucket, pose: {x: 9.0, y: 6.0}, variant: 2}
  - {id: ball_y1, class: ball, inside: bucket_y, pose: {x: 0.0, y: 0.0}, variant: 1}
  - {id: box_y, class: box, pose: {x: 3.5, y: 6.5, yaw: 0.3}, size: [0.6, 0.5, 0.35], variant: 2}
  - {id: bottle_y, class: bottle, inside: box_y, pose: {x: 0.1, y: 0.0}, variant: 1}
  - {id: drill_y, class: drill, inside: box_y, pose: {x: -0.15, y: 0.05}, variant: 2}
  - {id: table_y, class: table, pose: {x: 11.0, y: 10.0, yaw: 0.0}, size: [1.2, 0.8, 0.72], variant: 0}
  - {id: bowl_y, class: bowl, on: table_y, pose: {x: -0.3, y: 0.1}, variant: 3}
  - {id: crackers_y, class: crackers_box, on: table_y, pose: {x: 0.3, y: 0.0}, variant: 2}
  - {id: chair_y, class: chair, pose: {x: 11.0, y: 8.9, yaw: 1.5708}, variant: 2}
  - {id: plant_y1, class: plant, pose: {x: 1.0, y: 5.0}, variant: 2}
  - {id: plant_y2, class: plant, pose: {x: 14.8, y: 10.5}, variant: 1}
  - {id: backpack_y, class: backpack, pose: {x: 8.5, y: 1.5, yaw: 0.8}, variant: 3}
  - {id: ball_y2, class: ball, pose: {x: 6.0, y: 8.5}, variant: 2}
  - {id: can_y, class: can, pose: {x: 12.0, y: 6.8}, variant: 2}
  - {id: hammer_y, class: hammer, pose: {x: 4.5, y: 8.0, yaw: 2.0}, variant: 3}
  - {id: laptop_y, class: laptop, pose: {x: 9.8, y: 7.5, yaw: -0.5}, variant: 1}
  - {id: book_y, class: book, pose: {x: 13.5, y: 4.0, yaw: 0.2}, variant: 3}
  - {id: mug_y, class: mug, pose: {x: 7.5, y: 4.8}, variant: 2}
  - {id: ball_y3, class: ball, pose: {x: 13.5, y: 6.5}, variant: 0}
  - {id: can_y2, class: can, pose: {x: 3.0, y: 4.0}, variant: 1}
  - {id: hammer_y2, class: hammer, on: table_y, pose: {x: 0.0, y: -0.25}, variant: 1}
