# A sweep to try the machinery in a minute: the bundled worlds, AP and EP, a few perception cycles per
# task (the tasks do not finish; the rows, logs, resume and report are all there).
format: aptk-sweep/1
name: smoke
description: bundled worlds, AP and EP, 3 cycles per task (a minute)
closed_loop:
  worlds: [indoor-controlled, outdoor-exploratory]
modes: [ap, ep]
seeds: 0
config:
  max_cycles: 3
  compute: husky-2019  # the modeled clock: the same rows on any machine
