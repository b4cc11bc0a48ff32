# @package _global_
# The example of a dataset of your own: ETH/UCY's three Zara recordings in the generic format
# (data/raw/zara_generic, written by `python -m potential_field.data.generic_example`), at their native
# 25 fps. Choose it beside the built-in datasets with `-S 'data=[default,zara_generic]'` (the smoke
# profile does). A file like this one is all a new dataset needs: its reader settings, and the window,
# field and patch settings (here ETH/UCY's, as the same camera filmed it), and its fold.
data:
  zara_generic:
    format: generic
    root: data/raw/zara_generic      # dataset.yaml (rate, splits, target types) + one folder per recording
    frames_per_step: 1               # the ingested frames count resampled steps ...
    seconds_per_step: 0.4            # ... of 0.4 s (the recordings' own rate is in dataset.yaml)
    limits:
      world_bound_m: 10000.0
      max_speed_mps: 15.0
    scene_checks:
      min_share_in_image: 0.9
      min_image_px: 32
    regenerate_splits: false
windows:
  zara_generic: ${windows.eth_ucy}
fields:
  zara_generic: ${fields.eth_ucy}
patches:
  zara_generic: ${patches.eth_ucy}
evaluations:                         # one fold, named after the dataset: dataset.yaml's train/val/test recordings
  zara_generic: {benchmark: generic, dataset: zara_generic}
