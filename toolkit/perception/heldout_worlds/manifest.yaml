# The out-of-generator held-out set (toolkit/perception/outside.py): hand-written worlds, each with
# its own floor, wall and obstacle looks (the scene generator always uses the simulator's default
# looks), lighting range and background. Materials: two colours (hex) mixed by a pattern
# (plain, hstripe, check, vstripe, dots, noise, band, grain, rings, ribs) with a period in metres.
# Never used for training, calibration or selection.
format: aptk-perception-heldout/1
views:
  per_object: 2            # views aimed at each object from `distance`
  distance: [1.2, 3.5]     # metres
  close_per_object: 2      # extra close views of the small classes (scenes.SMALL)
  close_distance: [0.7, 1.3]
  seed: 4242
worlds:
  - file: lshape.yaml
    lighting: [0.7, 1.2]
    background: "3a3530"
    looks:
      floor: {a: "8a5a32", b: "6e4626", pattern: grain, scale: 0.12}     # wooden boards
      wall: {a: "7d93a8", b: "71879c", pattern: plain, scale: 0.3}       # blue-grey paint
      obstacle: {a: "e8e4dc", b: "d6d2ca", pattern: vstripe, scale: 0.4}  # white cabinets
      sideboard: {a: "4a2e1c", b: "3c2416", pattern: grain, scale: 0.08}
  - file: corridor.yaml
    lighting: [0.55, 1.0]
    background: "20242a"
    looks:
      floor: {a: "2c2c30", b: "bcbcb4", pattern: check, scale: 0.3}     # black and white tiles
      wall: {a: "9cb48c", b: "90a880", pattern: hstripe, scale: 0.6}     # green, dado stripe
      obstacle: {a: "b0402c", b: "9a3624", pattern: vstripe, scale: 0.3}  # red lockers
      bench_1: {a: "a07a48", b: "8a6a3c", pattern: grain, scale: 0.05}
      bench_2: {a: "a07a48", b: "8a6a3c", pattern: grain, scale: 0.05}
  - file: storage.yaml
    lighting: [0.6, 1.3]
    background: "151515"
    looks:
      floor: {a: "6c6c68", b: "5a5a56", pattern: noise, scale: 0.08}     # concrete
      wall: {a: "8c4a36", b: "c8bfae", pattern: hstripe, scale: 0.08}    # brick courses
      obstacle: {a: "c89a5a", b: "b0844a", pattern: grain, scale: 0.1}    # wooden crates
      crate_3: {a: "2a5a8c", b: "24507c", pattern: ribs, scale: 0.1}      # blue plastic
      crate_7: {a: "d8b02c", b: "c49c20", pattern: plain, scale: 0.2}     # yellow
      crate_8: {a: "3c6a34", b: "305a2a", pattern: vstripe, scale: 0.2}   # green
      crate_4: {a: "9a9aa0", b: "88888e", pattern: dots, scale: 0.15}     # grey metal
  - file: office.yaml
    lighting: [0.8, 1.35]
    background: "d0d0d4"
    looks:
      floor: {a: "34406a", b: "2c385c", pattern: dots, scale: 0.05}      # blue carpet
      wall: {a: "e0cfa8", b: "d4c39c", pattern: plain, scale: 0.3}       # beige
      obstacle: {a: "7a7e84", b: "6a6e74", pattern: hstripe, scale: 0.35} # grey filing cabinets
      partition_1: {a: "5a6a4a", b: "4e5e40", pattern: noise, scale: 0.04}
      partition_2: {a: "5a6a4a", b: "4e5e40", pattern: noise, scale: 0.04}
      column: {a: "f0f0ec", b: "e4e4e0", pattern: plain, scale: 0.3}
  - file: yard.yaml
    lighting: [0.8, 1.4]
    background: "a8b8c8"
    looks:
      floor: {a: "c8b08a", b: "b49c76", pattern: noise, scale: 0.15}     # sand
      wall: {a: "7a5a3a", b: "6a4c30", pattern: vstripe, scale: 0.12}    # wooden fence and shed
      obstacle: {a: "6a625a", b: "5a524a", pattern: noise, scale: 0.3}    # dark boulders
      boulder_2: {a: "a09888", b: "8e8676", pattern: noise, scale: 0.5}
  - file: kitchen.yaml
    lighting: [0.75, 1.25]
    background: "2a2a2a"
    looks:
      floor: {a: "e4e4e0", b: "c8c8c4", pattern: check, scale: 0.15}     # white tiles
      wall: {a: "e8c860", b: "dcbc54", pattern: plain, scale: 0.3}       # yellow paint
      obstacle: {a: "2c3038", b: "24282e", pattern: hstripe, scale: 0.45} # dark units
      fridge: {a: "d8dcdc", b: "ccd0d0", pattern: plain, scale: 0.3}
