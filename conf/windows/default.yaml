# Benchmark samples (stage `windows`): observed + predicted steps at 0.4 s.
eth_ucy:
  protocol: scene                  # windows slide over each file's frame grid
  obs_len: 8
  pred_len: 12
  stride: 1                        # window start advances one step
  min_agents: 2                    # a window counts only with >= 2 agents present in all its steps
sdd_trajnet:
  protocol: segment                # every TrajNet track is one 20-step segment and one target
  obs_len: 8
  pred_len: 12
sdd_raw:                           # the paper's SDD protocol: 3.2 s observed, 4 s predicted
  protocol: scene
  obs_len: 8
  pred_len: 10
  stride: 2                        # a window every 0.8 s (stride 1 doubles the field set on disk)
  min_agents: 1                    # SDD targets need no company
  target_types: [Pedestrian]       # targets are pedestrians; bikers, skaters, carts, cars and buses are neighbours
