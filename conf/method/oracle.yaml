# Oracle upper bound: the policy sees the true task state, no camera, no encoder.
name: oracle
pixels: false
ttt: null            # no test-time training
