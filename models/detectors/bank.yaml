format: aptk-detector-bank/1
runtime:
  intra_op_threads: 1
  workers: 1
detectors:
- name: ball
  type: tiny
  model: ball.onnx
  classes:
  - ball
  cost_s: 0.001825
  threshold: 0.3
  calibration:
    ball:
      a: 2.3628
      b: 0.2888
      base_rate: 0.7484
      n: 473
- name: box
  type: tiny
  model: box.onnx
  classes:
  - box
  cost_s: 0.001797
  threshold: 0.3
  calibration:
    box:
      a: 2.4018
      b: -0.6306
      base_rate: 0.5021
      n: 948
- name: crackers_box
  type: tiny
  model: crackers_box.onnx
  classes:
  - crackers_box
  cost_s: 0.001793
  threshold: 0.3
  calibration:
    crackers_box:
      a: 2.6815
      b: -0.6792
      base_rate: 0.6018
      n: 776
- name: drill
  type: tiny
  model: drill.onnx
  classes:
  - drill
  cost_s: 0.001963
  threshold: 0.3
  calibration:
    drill:
      a: 3.6805
      b: -0.0044
      base_rate: 0.6415
      n: 661
- name: mug
  type: tiny
  model: mug.onnx
  classes:
  - mug
  cost_s: 0.001961
  threshold: 0.3
  calibration:
    mug:
      a: 2.6183
      b: 0.0855
      base_rate: 0.5451
      n: 543
- name: bottle
  type: tiny
  model: bottle.onnx
  classes:
  - bottle
  cost_s: 0.001975
  threshold: 0.3
  calibration:
    bottle:
      a: 2.7386
      b: -0.0796
      base_rate: 0.5335
      n: 686
- name: bowl
  type: tiny
  model: bowl.onnx
  classes:
  - bowl
  cost_s: 0.001958
  threshold: 0.3
  calibration:
    bowl:
      a: 2.8062
      b: 0.0192
      base_rate: 0.5835
      n: 509
- name: can
  type: tiny
  model: can.onnx
  classes:
  - can
  cost_s: 0.001974
  threshold: 0.3
  calibration:
    can:
      a: 2.9814
      b: 0.4506
      base_rate: 0.6514
      n: 416
- name: chair
  type: tiny
  model: chair.onnx
  classes:
  - chair
  cost_s: 0.001971
  threshold: 0.3
  calibration:
    chair:
      a: 1.5855
      b: 0.9488
      base_rate: 0.7253
      n: 1103
- name: table
  type: tiny
  model: table.onnx
  classes:
  - table
  cost_s: 0.001965
  threshold: 0.3
  calibration:
    table:
      a: 1.5536
      b: 1.603
      base_rate: 0.8105
      n: 1203
- name: cone
  type: tiny
  model: cone.onnx
  classes:
  - cone
  cost_s: 0.001987
  threshold: 0.3
  calibration:
    cone:
      a: 3.1469
      b: -0.4648
      base_rate: 0.7217
      n: 575
- name: barrel
  type: tiny
  model: barrel.onnx
  classes:
  - barrel
  cost_s: 0.001986
  threshold: 0.3
  calibration:
    barrel:
      a: 2.3415
      b: 0.4006
      base_rate: 0.7283
      n: 725
- name: bucket
  type: tiny
  model: bucket.onnx
  classes:
  - bucket
  cost_s: 0.001973
  threshold: 0.3
  calibration:
    bucket:
      a: 3.4078
      b: -0.6465
      base_rate: 0.5508
      n: 777
- name: backpack
  type: tiny
  model: backpack.onnx
  classes:
  - backpack
  cost_s: 0.001975
  threshold: 0.3
  calibration:
    backpack:
      a: 2.7642
      b: -0.2161
      base_rate: 0.5545
      n: 871
- name: book
  type: tiny
  model: book.onnx
  classes:
  - book
  cost_s: 0.001938
  threshold: 0.3
  calibration:
    book:
      a: 3.1768
      b: -1.0388
      base_rate: 0.404
      n: 901
- name: hammer
  type: tiny
  model: hammer.onnx
  classes:
  - hammer
  cost_s: 0.001929
  threshold: 0.3
  calibration:
    hammer:
      a: 2.879
      b: -0.0626
      base_rate: 0.5964
      n: 498
- name: banana
  type: tiny
  model: banana.onnx
  classes:
  - banana
  cost_s: 0.001883
  threshold: 0.3
  calibration:
    banana:
      a: 1.9662
      b: 1.5888
      base_rate: 0.8788
      n: 264
- name: apple
  type: tiny
  model: apple.onnx
  classes:
  - apple
  cost_s: 0.001971
  threshold: 0.3
  calibration:
    apple:
      a: 1.7888
      b: 0.0139
      base_rate: 0.6263
      n: 289
- name: plant
  type: tiny
  model: plant.onnx
  classes:
  - plant
  cost_s: 0.001931
  threshold: 0.3
  calibration:
    plant:
      a: 2.8215
      b: -0.7122
      base_rate: 0.5687
      n: 677
- name: laptop
  type: tiny
  model: laptop.onnx
  classes:
  - laptop
  cost_s: 0.001961
  threshold: 0.3
  calibration:
    laptop:
      a: 2.692
      b: -0.8545
      base_rate: 0.5169
      n: 739
- name: general
  type: tiny
  model: general.onnx
  classes:
  - ball
  - bottle
  - mug
  - bowl
  - banana
  - apple
  - chair
  - plant
  - table
  - laptop
  - backpack
  - book
  cost_s: 0.002043
  threshold: 0.3
  calibration:
    ball:
      a: 3.7932
      b: 1.503
      base_rate: 0.4982
      n: 548
    bottle:
      a: 3.1745
      b: 1.6206
      base_rate: 0.6477
      n: 474
    mug:
      a: 3.2752
      b: 1.7932
      base_rate: 0.5323
      n: 387
    bowl:
      a: 2.8478
      b: 0.3066
      base_rate: 0.2989
      n: 716
    banana:
      a: 2.2921
      b: 1.9438
      base_rate: 0.6396
      n: 111
    apple:
      a: 3.2117
      b: 1.4898
      base_rate: 0.3895
      n: 190
    chair:
      a: 2.3047
      b: 1.1841
      base_rate: 0.6172
      n: 734
    plant:
      a: 2.9004
      b: 0.7112
      base_rate: 0.6571
      n: 560
    table:
      a: 1.9456
      b: 1.9098
      base_rate: 0.7608
      n: 924
    laptop:
      a: 3.6346
      b: 0.5167
      base_rate: 0.4375
      n: 800
    backpack:
      a: 2.7828
      b: 0.9335
      base_rate: 0.5647
      n: 719
    book:
      a: 3.252
      b: 0.5687
      base_rate: 0.4836
      n: 701
