# The Husky's on-board computer as Patki et al. (CoRL 2019) measured it; derivation in docs/results.md.
# EP ran one YOLOv3 (COCO) and 15 tiny YOLOv3 detectors at 4.141 s per perception loop; AP ran two tiny
# YOLOv3 detectors (ball, box) for "retrieve the ball inside the box" at 0.700 s per loop. With the
# detectors' cost in the ratio of their published operation counts (65.86 vs 5.56 GFLOPs at 416 x 416)
# the two loops give one tiny detector, one YOLOv3 and the rest of the loop.
format: aptk-compute-profile/1
name: husky-2019
description: Husky A200 computer of the paper (EP 4.141 s / AP 0.700 s per perception loop)
per_cycle_s: 0.4230      # mapping, localization, behavior inference, planning: the loop without detectors
instruction_s: 0.0       # the paper does not report the language step; it is not charged
architectures:           # seconds per frame per detector of this architecture
  yolov3: 1.6406
  yolov3-tiny: 0.1385
detectors:               # our bank's detectors -> architecture; the multi-class `general` stands for COCO YOLOv3
  general: yolov3
default_architecture: yolov3-tiny
