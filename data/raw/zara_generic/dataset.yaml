# ETH/UCY Zara at 25 fps, in the generic dataset format (written by potential_field.data.generic_example).
frames_per_step: 1
seconds_per_step: 0.04
units: meters
image: reference.png
homography: H_img2world_uv.txt
splits: {train: [zara02], val: [zara03], test: [zara01]}
target_types: [Pedestrian]
