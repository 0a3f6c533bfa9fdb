# Topic profile of a Clearpath Husky with a RealSense D435 and a Hokuyo, as the simulator records it
# and as the real robot's drivers publish it. Each role lists candidate topics, most preferred first;
# the first one present in the log is used. See docs/ingest.md.
name: husky
description: Husky + RealSense D435 (colour, aligned depth) + Hokuyo UST-10LX, robot_localization odometry
roles:
  rgb: [/camera/color/image_raw, /camera/color/image_raw/compressed, /camera/image_raw]
  depth: [/camera/aligned_depth_to_color/image_raw, /camera/depth/image_rect_raw]
  camera_info: [/camera/color/camera_info, /camera/camera_info]
  odometry: [/odometry/filtered, /husky_velocity_controller/odom, /odom]
  tf: [/tf]
  tf_static: [/tf_static]
  scan: [/scan, /front/scan]
  instruction: [/instruction]
  ground_truth: [/sim/ground_truth]
  world: [/sim/world]
