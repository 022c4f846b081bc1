# MVP baseline: pixels + proprio through a frozen pre-trained encoder.
name: mvp
pixels: true
ttt: null            # no test-time training
