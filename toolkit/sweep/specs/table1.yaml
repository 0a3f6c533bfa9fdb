# The paper's Table 1 protocol (Patki et al. 2019, Sec. 5) over the bundled worlds: the controlled indoor
# and the exploratory outdoor experiment, AP and EP, seeds 0-9 (40 episodes), on the measured clock
# (this machine's wall time; add `config: {compute: husky-2019}` for the paper's computer).
format: aptk-sweep/1
name: table1
description: the paper's Table 1 protocol, bundled worlds, AP and EP, seeds 0-9
closed_loop:
  worlds: [indoor-controlled, outdoor-exploratory]
modes: [ap, ep]
seeds: 0-9
