# TTT's settings, written once (ttt_mc.ttt.settings.TTTSettings): training's method.ttt (conf/method/ttt.yaml),
# deployment's adapt (conf/evaluate.yaml), the probe's and the reconstruction demo's ttt compose this file and
# change a few values. Every default is the paper's TTT.
every_k: 20         # training: policy iterations between rounds (deployment paces itself: adapt.every)
steps: epoch        # gradient steps per round; epoch: one pass over the round's frames (frames / batch_size)
batch_size: 64
mask_ratio: 0.75
optimizer: sgd      # sgd (momentum 0.9, as TTT-MAE) | adam | adamw
lr: 1.0e-3
# Encoder-only checkpoints (official MAE, MVP) carry no decoder: train one on task frames first, encoder frozen.
decoder_warmup_steps: 200
decoder_warmup_frames: 1024
# TTT variants (ttt_mc.ttt.variants)
loss_on_visible: false  # true: the reconstruction loss on the visible patches too (MAE's: masked ones only)
trainable: all      # which encoder parameters adapt: all | norms (LayerNorm weights and biases) | last_blocks
last_blocks: 2      # trainable=last_blocks: the last N transformer blocks and the final norm
anchor: none        # a pull to the pre-TTT encoder: none | weights (L2 to its weights) | features (MSE to its cls)
anchor_weight: 1.0  # the anchor term's weight (weights + sgd: keep lr x anchor_weight well below 1)
# Feature alignment (ttt_mc.align; deployment's adapt=align, the transfer probe's alignment rows): the cls feature
# the policy reads held to the training frames' mean and covariance, with the optimizer, lr, steps and batch above
align: recolor      # recolor: whiten with the running test moments, colour with the training ones (no gradient)
                    # | recolor_diagonal: the same with the variances alone (per feature, as AdaBN)
                    # | gradient: TTT++'s mean + covariance loss on the encoder's LayerNorms
align_prior: 256    # recolor: the training moments count as this many frames in the running test estimates
align_queue: 256    # gradient: the last N features (detached) beside each batch's in its moments, as TTT++'s queue
