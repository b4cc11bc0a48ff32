# Agent-frame image patches and the environment training set (stage `patches`), per dataset.
eth_ucy:
  border_value: 0                  # fill of patch cells outside the scene image
  chunk_patches: 4096              # patches per warp batch (bounds memory)
  environment:                     # (image patch, field, mask) of trajectory pieces crossing left -> right
    centre_grid_m: 3.0             # candidate centres: 3 m squares of the walked area ...
    min_points: 10                 # ... holding at least this many trajectory points
    max_centres: 32                # per source file, drawn with the seed below
    rotations: 8                   # 45 degrees apart
    max_angle_deg: 45.0            # net motion within +-45 degrees of +u ...
    min_net_u_fraction: 0.25       # ... and at least a quarter of the patch width (6 m) along +u
    require_entry_exit: false      # scenes are barely wider than a patch: tracks may start/end inside
    min_inside_points: 2
    max_pieces_per_patch: 4        # random (seeded) pieces kept per rotated patch: bounds disk use
    seed: 0
sdd_trajnet:
  border_value: 0
  chunk_patches: 4096
  environment:
    centre_grid_m: 3.0
    min_points: 10
    max_centres: 24
    max_pieces_per_patch: 3
    rotations: 8
    max_angle_deg: 45.0
    min_net_u_fraction: 0.25
    require_entry_exit: false
    min_inside_points: 2
    seed: 0
sdd_raw:
  border_value: 0
  chunk_patches: 4096
  environment:
    centre_grid_m: 3.0
    min_points: 10
    max_centres: 24
    max_pieces_per_patch: 3
    rotations: 8
    max_angle_deg: 45.0
    min_net_u_fraction: 0.25
    require_entry_exit: false
    min_inside_points: 2
    seed: 0
