# TTT-MC whose encoder is pulled to its pre-TTT self: the paper's TTT plus a feature anchor (the MSE between the
# adapted and the frozen pre-TTT encoder's cls feature on the same frames; docs/probe.md ranks the variants).
defaults:
  - ttt
  - _self_
name: ttt_anchor
ttt:
  anchor: features
