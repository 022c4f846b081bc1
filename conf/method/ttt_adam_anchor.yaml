# TTT-MC with Adam and an L2 pull to the pre-TTT weights (anchor: weights, weight 1). SGD at the paper's lr barely
# moves the encoder in a cpu_long run's rounds; Adam moves it and erases the goal, and of the variants that keep the
# goal under Adam the probe ranks this one first (docs/probe.md). The encoder71_reach grid's third method.
defaults:
  - ttt
  - _self_
name: ttt_adam_anchor
ttt:
  optimizer: adam
  anchor: weights
