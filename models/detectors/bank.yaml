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
- name: box
  type: tiny
  model: box.onnx
  classes:
  - box
  cost_s: 0.001797
  threshold: 0.3
- name: crackers_box
  type: tiny
  model: crackers_box.onnx
  classes:
  - crackers_box
  cost_s: 0.001793
  threshold: 0.3
- name: drill
  type: tiny
  model: drill.onnx
  classes:
  - drill
  cost_s: 0.001963
  threshold: 0.3
- name: mug
  type: tiny
  model: mug.onnx
  classes:
  - mug
  cost_s: 0.001961
  threshold: 0.3
- name: bottle
  type: tiny
  model: bottle.onnx
  classes:
  - bottle
  cost_s: 0.001975
  threshold: 0.3
- name: bowl
  type: tiny
  model: bowl.onnx
  classes:
  - bowl
  cost_s: 0.001958
  threshold: 0.3
- name: can
  type: tiny
  model: can.onnx
  classes:
  - can
  cost_s: 0.001974
  threshold: 0.3
- name: chair
  type: tiny
  model: chair.onnx
  classes:
  - chair
  cost_s: 0.001971
  threshold: 0.3
- name: table
  type: tiny
  model: table.onnx
  classes:
  - table
  cost_s: 0.001965
  threshold: 0.3
- name: cone
  type: tiny
  model: cone.onnx
  classes:
  - cone
  cost_s: 0.001987
  threshold: 0.3
- name: barrel
  type: tiny
  model: barrel.onnx
  classes:
  - barrel
  cost_s: 0.001986
  threshold: 0.3
- name: bucket
  type: tiny
  model: bucket.onnx
  classes:
  - bucket
  cost_s: 0.001973
  threshold: 0.3
- name: backpack
  type: tiny
  model: backpack.onnx
  classes:
  - backpack
  cost_s: 0.001975
  threshold: 0.3
- name: book
  type: tiny
  model: book.onnx
  classes:
  - book
  cost_s: 0.001938
  threshold: 0.3
- name: hammer
  type: tiny
  model: hammer.onnx
  classes:
  - hammer
  cost_s: 0.001929
  threshold: 0.3
- name: banana
  type: tiny
  model: banana.onnx
  classes:
  - banana
  cost_s: 0.001883
  threshold: 0.3
- name: apple
  type: tiny
  model: apple.onnx
  classes:
  - apple
  cost_s: 0.001971
  threshold: 0.3
- name: plant
  type: tiny
  model: plant.onnx
  classes:
  - plant
  cost_s: 0.001931
  threshold: 0.3
- name: laptop
  type: tiny
  model: laptop.onnx
  classes:
  - laptop
  cost_s: 0.001961
  threshold: 0.3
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
