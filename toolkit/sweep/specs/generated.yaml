# The generated world families of the closed-loop issue: 20 worlds of each family (world seeds 0-19),
# AP and EP, run seed 0.
format: aptk-sweep/1
name: generated
description: generated worlds, 20 per family, AP and EP, seed 0
closed_loop:
  families:
    indoor: 0-19
    outdoor: 0-19
modes: [ap, ep]
seeds: 0
