# TTT-MC adapting only the encoder's LayerNorm weights and biases: the paper's TTT with trainable=norms, the variant
# the probe ranks first (under Adam it keeps the goal best; under SGD no variant moves it: docs/probe.md).
defaults:
  - ttt
  - _self_
name: ttt_norms
ttt:
  trainable: norms
