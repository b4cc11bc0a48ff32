# The robustness check (stage `robustness`, reports/robustness.md): each fold's networks on its validation files
# read at other time scales (samples/time_scaled.py: every track resampled at the factor's multiple of its own
# 0.4 s steps, so speeds are times the factor and the paths the same). In-domain validation cannot show a speed
# regime no network saw, yet eth's test steps are about 3x its training files' median (issue 34, cause 5).
benchmark: eth_ucy                 # the folds' benchmark and dataset (every fold below is one of its evaluations)
dataset: eth_ucy
folds: [eth, hotel, univ, zara1, zara2]
time_scales: [0.6, 1.0, 1.67]      # 1.0: the stored validation files, the row the others are read against
methods: [cvm, linear, pf]
every_nth_window: 1                # 1: every window; n > 1 keeps every n-th window of each file (a cheaper check)
