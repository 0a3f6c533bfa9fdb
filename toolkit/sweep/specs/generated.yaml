# The generated world families of the closed-loop issue: 20 worlds of each family (world seeds 0-19),
# AP and EP, run seed 0, on the husky-2019 compute profile (the modeled clock: runs repeat exactly, and
# the rows are the same on any machine).
format: aptk-sweep/1
name: generated
description: generated worlds, 20 of each family, AP and EP, seed 0, husky-2019 clock
closed_loop:
  families:
    indoor: 0-19
    outdoor: 0-19
    indoor-rooms: 0-19
    indoor-clutter: 0-19
    outdoor-far: 0-19
modes: [ap, ep]
seeds: 0
config:
  compute: husky-2019
