format: aptk-detector-bank/1
runtime:
  intra_op_threads: 1
  workers: 2
detectors:
- name: ball
  type: tiny
  model: ball.onnx
  classes:
  - ball
  cost_s: 0.001937
  threshold: 0.3
  calibration:
    ball:
      a: 2.3628
      b: 0.2888
      base_rate: 0.7484
      n: 473
      size:
        mu_real: 0.0297
        sd_real: 0.1054
        mu_false: 0.0106
        sd_false: 0.5022
        n: 439
      recall: 0.9655
- name: box
  type: tiny
  model: box.onnx
  classes:
  - box
  cost_s: 0.001935
  threshold: 0.3
  calibration:
    box:
      a: 2.4018
      b: -0.6306
      base_rate: 0.5021
      n: 948
      size:
        mu_real: 0.3769
        sd_real: 0.282
        mu_false: -0.2919
        sd_false: 0.5072
        n: 602
      recall: 0.9605
- name: crackers_box
  type: tiny
  model: crackers_box.onnx
  classes:
  - crackers_box
  cost_s: 0.001952
  threshold: 0.35
  calibration:
    crackers_box:
      a: 2.6815
      b: -0.6792
      base_rate: 0.6018
      n: 776
      size:
        mu_real: 0.9365
        sd_real: 0.2741
        mu_false: 0.5857
        sd_false: 0.5391
        n: 681
      recall: 0.9886
- name: drill
  type: tiny
  model: drill.onnx
  classes:
  - drill
  cost_s: 0.00192
  threshold: 0.35
  calibration:
    drill:
      a: 3.6805
      b: -0.0044
      base_rate: 0.6415
      n: 661
      size:
        mu_real: 0.7925
        sd_real: 0.2648
        mu_false: 0.5872
        sd_false: 0.5294
        n: 596
      recall: 1.0
- name: mug
  type: tiny
  model: mug.onnx
  classes:
  - mug
  cost_s: 0.004987
  threshold: 0.3
  calibration:
    mug:
      a: 2.876
      b: 0.1495
      base_rate: 0.7213
      n: 427
      size:
        mu_real: 0.1001
        sd_real: 0.2231
        mu_false: 0.1997
        sd_false: 0.6095
        n: 389
      recall: 1.0
- name: bottle
  type: tiny
  model: bottle.onnx
  classes:
  - bottle
  cost_s: 0.001943
  threshold: 0.35
  calibration:
    bottle:
      a: 2.7386
      b: -0.0796
      base_rate: 0.5335
      n: 686
      size:
        mu_real: 0.2764
        sd_real: 0.2185
        mu_false: 0.4202
        sd_false: 0.6277
        n: 630
      recall: 0.8276
- name: bowl
  type: tiny
  model: bowl.onnx
  classes:
  - bowl
  cost_s: 0.001978
  threshold: 0.35
  calibration:
    bowl:
      a: 2.8062
      b: 0.0192
      base_rate: 0.5835
      n: 509
      size:
        mu_real: 0.0782
        sd_real: 0.132
        mu_false: -0.1085
        sd_false: 0.5214
        n: 446
      recall: 1.0
- name: can
  type: tiny
  model: can.onnx
  classes:
  - can
  cost_s: 0.001938
  threshold: 0.35
  calibration:
    can:
      a: 2.9814
      b: 0.4506
      base_rate: 0.6514
      n: 416
      size:
        mu_real: 0.2618
        sd_real: 0.1799
        mu_false: 0.4779
        sd_false: 0.3792
        n: 386
      recall: 0.9143
- name: chair
  type: tiny
  model: chair.onnx
  classes:
  - chair
  cost_s: 0.00065
  threshold: 0.3
  nms_iou: 0.5
  calibration:
    chair:
      a: 2.1303
      b: 0.3335
      base_rate: 0.7496
      n: 615
      size:
        mu_real: 0.3467
        sd_real: 0.2684
        mu_false: 0.1615
        sd_false: 0.6372
        n: 414
      recall: 0.9104
- name: table
  type: tiny
  model: table.onnx
  classes:
  - table
  cost_s: 0.000654
  threshold: 0.35
  nms_iou: 0.5
  calibration:
    table:
      a: 3.1888
      b: 1.1837
      base_rate: 0.8566
      n: 509
      size:
        mu_real: 0.6515
        sd_real: 0.4218
        mu_false: 0.1376
        sd_false: 0.6409
        n: 261
      recall: 0.918
- name: cone
  type: tiny
  model: cone.onnx
  classes:
  - cone
  cost_s: 0.001938
  threshold: 0.45
  calibration:
    cone:
      a: 3.1469
      b: -0.4648
      base_rate: 0.7217
      n: 575
      size:
        mu_real: 0.1875
        sd_real: 0.1978
        mu_false: -0.5638
        sd_false: 0.5389
        n: 474
      recall: 1.0
- name: barrel
  type: tiny
  model: barrel.onnx
  classes:
  - barrel
  cost_s: 0.00204
  threshold: 0.3
  nms_iou: 0.5
  calibration:
    barrel:
      a: 2.6918
      b: -0.091
      base_rate: 0.6947
      n: 642
      size:
        mu_real: 0.0171
        sd_real: 0.1295
        mu_false: -0.611
        sd_false: 0.4241
        n: 390
      recall: 0.9279
- name: bucket
  type: tiny
  model: bucket.onnx
  classes:
  - bucket
  cost_s: 0.002042
  threshold: 0.35
  calibration:
    bucket:
      a: 3.4078
      b: -0.6465
      base_rate: 0.5508
      n: 777
      size:
        mu_real: 0.0377
        sd_real: 0.1124
        mu_false: -0.4917
        sd_false: 0.7224
        n: 667
      recall: 0.9179
- name: backpack
  type: tiny
  model: backpack.onnx
  classes:
  - backpack
  cost_s: 0.002824
  threshold: 0.3
  calibration:
    backpack:
      a: 2.7642
      b: -0.2161
      base_rate: 0.5545
      n: 871
      size:
        mu_real: 0.4384
        sd_real: 0.2397
        mu_false: -0.0035
        sd_false: 0.6349
        n: 705
      recall: 0.9767
- name: book
  type: tiny
  model: book.onnx
  classes:
  - book
  cost_s: 0.001927
  threshold: 0.4
  calibration:
    book:
      a: 3.1768
      b: -1.0388
      base_rate: 0.404
      n: 901
      size:
        mu_real: 0.4782
        sd_real: 0.167
        mu_false: 0.2283
        sd_false: 0.4853
        n: 780
      recall: 0.9643
- name: hammer
  type: tiny
  model: hammer.onnx
  classes:
  - hammer
  cost_s: 0.004892
  threshold: 0.3
  calibration:
    hammer:
      a: 3.1923
      b: 0.1421
      base_rate: 0.6733
      n: 450
      size:
        mu_real: 0.8174
        sd_real: 0.3987
        mu_false: 0.715
        sd_false: 0.6092
        n: 357
      recall: 0.9394
- name: banana
  type: tiny
  model: banana.onnx
  classes:
  - banana
  cost_s: 0.004917
  threshold: 0.35
  calibration:
    banana:
      a: 1.8142
      b: 1.2703
      base_rate: 0.8555
      n: 256
      size:
        mu_real: 0.8994
        sd_real: 0.3443
        mu_false: 1.1736
        sd_false: 0.4973
        n: 226
- name: apple
  type: tiny
  model: apple.onnx
  classes:
  - apple
  cost_s: 0.004853
  threshold: 0.3
  calibration:
    apple:
      a: 2.2915
      b: 0.5565
      base_rate: 0.7571
      n: 247
      size:
        mu_real: 0.0609
        sd_real: 0.1462
        mu_false: 0.3435
        sd_false: 0.5834
        n: 230
      recall: 0.9231
- name: plant
  type: tiny
  model: plant.onnx
  classes:
  - plant
  cost_s: 0.001944
  threshold: 0.3
  calibration:
    plant:
      a: 2.8215
      b: -0.7122
      base_rate: 0.5687
      n: 677
      size:
        mu_real: -0.05
        sd_real: 0.1445
        mu_false: -0.4768
        sd_false: 0.731
        n: 543
      recall: 1.0
- name: laptop
  type: tiny
  model: laptop.onnx
  classes:
  - laptop
  cost_s: 0.001911
  threshold: 0.3
  calibration:
    laptop:
      a: 2.692
      b: -0.8545
      base_rate: 0.5169
      n: 739
      size:
        mu_real: 0.485
        sd_real: 0.2749
        mu_false: -0.1734
        sd_false: 0.6065
        n: 549
      recall: 0.9712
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
  cost_s: 0.002032
  threshold: 0.3
  calibration:
    ball:
      a: 3.7932
      b: 1.503
      base_rate: 0.4982
      n: 548
      size:
        mu_real: 0.0555
        sd_real: 0.165
        mu_false: 0.1252
        sd_false: 0.4337
        n: 520
      recall: 0.7241
    bottle:
      a: 3.1745
      b: 1.6206
      base_rate: 0.6477
      n: 474
      size:
        mu_real: 0.3154
        sd_real: 0.2832
        mu_false: 0.5408
        sd_false: 0.5622
        n: 437
      recall: 0.569
    mug:
      a: 3.2752
      b: 1.7932
      base_rate: 0.5323
      n: 387
      size:
        mu_real: 0.1832
        sd_real: 0.2243
        mu_false: 0.3154
        sd_false: 0.4289
        n: 365
      recall: 0.1579
    bowl:
      a: 2.8478
      b: 0.3066
      base_rate: 0.2989
      n: 716
      size:
        mu_real: 0.0749
        sd_real: 0.1534
        mu_false: 0.0171
        sd_false: 0.4396
        n: 683
      recall: 0.6944
    banana:
      a: 2.2921
      b: 1.9438
      base_rate: 0.6396
      n: 111
      size:
        mu_real: 1.0318
        sd_real: 0.2631
        mu_false: 1.3954
        sd_false: 0.4918
        n: 104
    apple:
      a: 3.2117
      b: 1.4898
      base_rate: 0.3895
      n: 190
      size:
        mu_real: 0.1292
        sd_real: 0.2
        mu_false: 0.5251
        sd_false: 0.3317
        n: 185
      recall: 0.0769
    chair:
      a: 2.3047
      b: 1.1841
      base_rate: 0.6172
      n: 734
      size:
        mu_real: 0.1616
        sd_real: 0.3363
        mu_false: -0.132
        sd_false: 0.5414
        n: 537
      recall: 0.7463
    plant:
      a: 2.9004
      b: 0.7112
      base_rate: 0.6571
      n: 560
      size:
        mu_real: -0.0415
        sd_real: 0.1457
        mu_false: -0.2767
        sd_false: 0.756
        n: 466
      recall: 0.9804
    table:
      a: 1.9456
      b: 1.9098
      base_rate: 0.7608
      n: 924
      size:
        mu_real: 0.3841
        sd_real: 0.4602
        mu_false: -0.0142
        sd_false: 0.4254
        n: 683
      recall: 0.5328
    laptop:
      a: 3.6346
      b: 0.5167
      base_rate: 0.4375
      n: 800
      size:
        mu_real: 0.4969
        sd_real: 0.2212
        mu_false: 0.0556
        sd_false: 0.5514
        n: 668
      recall: 0.8558
    backpack:
      a: 2.7828
      b: 0.9335
      base_rate: 0.5647
      n: 719
      size:
        mu_real: 0.4873
        sd_real: 0.2273
        mu_false: 0.3463
        sd_false: 0.6171
        n: 606
      recall: 0.8217
    book:
      a: 3.252
      b: 0.5687
      base_rate: 0.4836
      n: 701
      size:
        mu_real: 0.5153
        sd_real: 0.1709
        mu_false: 0.1241
        sd_false: 0.3561
        n: 629
      recall: 0.9107
