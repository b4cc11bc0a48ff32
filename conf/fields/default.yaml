# Potential labels and dense fields (stage `label`), per dataset. SDD uses the same metric geometry
# (TrajNet meters = pixels x Ratio).
eth_ucy:
  geometry:
    height_cells: 32               # 32 x 32 cells of 0.75 m: the same 24 m x 24 m patch as 64 x 64 at 0.375 m,
    width_cells: 32                # at a quarter of the inference cost (the 2,000 agents/s target; BENCHMARKS.md)
    metres_per_cell: 0.75
    agent_col: 12.0                # last observed position 9 m from the left edge: 15 m ahead, 9 m behind
    agent_row: 16.0
    heading: last_step             # +u = the last observed step (net_past: last minus first position; least_squares: see heading_steps)
    heading_steps: 2               # k: least_squares fits the last k observed positions (k = 2 is the last step)
                                   # world_y (optional, default up): ETH/UCY's meters are y-up, so +v is the agent's left
  width_cells: 1.5                 # trajectory width w (1.125 m): cells within w/2 of the polyline are visited
  neighbour_radius_m: 5.0          # r: neighbours within r of the target at the last observed step
  stopped_speed_mps: 0.2           # observed feature `stopped`: the last observed step slower than this
  chunk_targets: 1024              # targets per vectorised chunk (bounds memory; the unit of parallel work)
  workers: 2                       # labelling processes (one torch thread each); the outputs do not depend on it
sdd_trajnet:
  geometry:
    height_cells: 32
    width_cells: 32
    metres_per_cell: 0.75
    agent_col: 12.0
    agent_row: 16.0
    heading: last_step
    heading_steps: 2
    world_y: down                  # pixels x ratio: y points down the image, so +v is mirrored to the agent's left
  width_cells: 1.5
  neighbour_radius_m: 5.0
  stopped_speed_mps: 0.2
  chunk_targets: 1024
  workers: 2
sdd_raw:                           # the paper's SDD protocol: meters = pixels x the video's estimated scale
  geometry:
    height_cells: 32
    width_cells: 32
    metres_per_cell: 0.75
    agent_col: 12.0
    agent_row: 16.0
    heading: last_step
    heading_steps: 2
    world_y: down                  # pixels x ratio: y points down the image, so +v is mirrored to the agent's left
  width_cells: 1.5
  neighbour_radius_m: 5.0
  stopped_speed_mps: 0.2
  chunk_targets: 1024
  workers: 2
