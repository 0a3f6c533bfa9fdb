# The paper's two-command protocol on the two bundled worlds, AP and EP, one seed, on the husky-2019
# compute profile (Table 1 of Patki et al. 2019 with the robot's computer modeled): 4 full episodes.
format: aptk-sweep/1
name: paper
description: the paper's protocol on the bundled worlds, AP and EP, on the husky-2019 clock
closed_loop:
  worlds: [indoor-controlled, outdoor-exploratory]
modes: [ap, ep]
seeds: 0
config: {compute: husky-2019}
