# TTT-MC with Adam and an L2 pull to the pre-TTT weights (anchor: weights, weight 1). A cpu_long run's SGD rounds at
# the paper's lr leave the probe where it was; Adam's erase the goal, and of the variants that keep the goal under
# Adam the probe ranks this one first (docs/probe.md). The encoder71_reach grid's third method.
defaults:
  - ttt
  - _self_
name: ttt_adam_anchor
ttt:
  optimizer: adam
  anchor: weights
