# Potential labels and dense fields (stage `label`), per dataset. SDD uses the same metric geometry
# (TrajNet meters = pixels x Ratio).
eth_ucy:
  geometry:
    height_cells: 64
    width_cells: 64
    metres_per_cell: 0.375         # 24 m x 24 m patch
    agent_col: 24.0                # last observed position 9 m from the left edge: 15 m ahead, 9 m behind
    agent_row: 32.0
    heading: last_step             # +u = the last observed step (net_past: last minus first position)
  width_cells: 3.0                 # trajectory width w: cells within w/2 of the polyline are visited
  neighbour_radius_m: 5.0          # r: neighbours within r of the target at the last observed step
  chunk_targets: 1024              # targets per vectorised chunk (bounds memory; the unit of parallel work)
  workers: 2                       # labelling processes (one torch thread each); the outputs do not depend on it
sdd_trajnet:
  geometry:
    height_cells: 64
    width_cells: 64
    metres_per_cell: 0.375
    agent_col: 24.0
    agent_row: 32.0
    heading: last_step
  width_cells: 3.0
  neighbour_radius_m: 5.0
  chunk_targets: 1024
  workers: 2
sdd_raw:                           # the paper's SDD protocol: meters = pixels x the video's estimated scale
  geometry:
    height_cells: 64
    width_cells: 64
    metres_per_cell: 0.375
    agent_col: 24.0
    agent_row: 32.0
    heading: last_step
  width_cells: 3.0
  neighbour_radius_m: 5.0
  chunk_targets: 1024
  workers: 2
