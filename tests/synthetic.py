"""Tiny synthetic datasets written by the tests: the real layouts of data/raw, a few agents each."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

# Scene images hold their tracks, as real ones do (ingest checks it: data.*.scene_checks): ETH/UCY's
# 512 px at 0.1 m per pixel span +-25.6 m around the world origin at the image centre (256, 256), the
# walkers' whole range; SDD's 1024 px hold the TrajNet pixels (meters / Ratio) and the raw boxes.
IMAGE_PX = 512
SDD_IMAGE_PX = 1024
ORIGIN_PX = 256.0
H_IMG2WORLD = np.array([[0.1, 0.0, -0.1 * ORIGIN_PX], [0.0, 0.1, -0.1 * ORIGIN_PX], [0.0, 0.0, 1.0]])


def write_image(path: Path, size: int = IMAGE_PX) -> None:
    """A textured image (PNG or JPEG by suffix): 64 x 64 random blocks scaled up (small files)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(0)
    blocks = rng.integers(0, 255, (64, 64, 3), dtype=np.uint8)
    cv2.imwrite(str(path), cv2.resize(blocks, (size, size), interpolation=cv2.INTER_NEAREST))


def write_homography(path: Path, matrix: np.ndarray = H_IMG2WORLD) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savetxt(path, matrix, header="image [u, v, 1] -> world [x, y, 1]")


def walkers(n_agents: int, n_steps: int, first_frame: int, frames_per_step: int, seed: int) -> list[tuple]:
    """Rows ``(frame, agent, x, y)``: agents walking straight at ~1.2 m/s, entering one after another."""
    rng = np.random.default_rng(seed)
    rows = []
    for agent in range(1, n_agents + 1):
        start = rng.uniform(-2.0, 2.0, 2)
        velocity = rng.normal(0.0, 1.0, 2)
        velocity *= 0.48 / np.linalg.norm(velocity)  # meters per 0.4 s step
        offset = (agent - 1) * 2
        for step in range(n_steps):
            xy = start + velocity * step + rng.normal(0, 0.01, 2)
            rows.append((first_frame + (offset + step) * frames_per_step, agent, xy[0], xy[1]))
    return sorted(rows)


def write_eth_file(path: Path, rows: list[tuple]) -> None:
    """SGAN split-file format: ``frame<TAB>agent<TAB>x<TAB>y`` with floats."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("".join(f"{f:.1f}\t{a:.1f}\t{x:.4f}\t{y:.4f}\n" for f, a, x, y in rows))


ETH_UCY_SCENES = {"biwi_eth": "eth", "biwi_hotel": "hotel"}


def write_eth_ucy(root: Path) -> None:
    """Two folds (eth, hotel), each testing on the other scene's full file, as in the SGAN release."""
    files = {
        "biwi_eth": walkers(6, 40, 780, 10, seed=1),
        "biwi_hotel": walkers(6, 40, 0, 10, seed=2),
    }
    for prefix, scene in ETH_UCY_SCENES.items():
        write_image(root / scene / "reference.png")
        write_homography(root / scene / "H_img2world_uv.txt")
    for fold, other in (("eth", "biwi_hotel"), ("hotel", "biwi_eth")):
        test = "biwi_eth" if fold == "eth" else "biwi_hotel"
        split = root / "sgan_splits" / fold
        write_eth_file(split / "test" / f"{test}.txt", files[test])
        rows = files[other]  # overlapping time ranges, each long enough for windows
        train_end, val_start = rows[int(len(rows) * 0.7)][0], rows[int(len(rows) * 0.4)][0]
        write_eth_file(split / "train" / f"{other}_train.txt", [r for r in rows if r[0] < train_end])
        write_eth_file(split / "val" / f"{other}_val.txt", [r for r in rows if r[0] >= val_start])


def write_trajnet_file(path: Path, n_segments: int, seed: int, ratio: float) -> None:
    """TrajNet format: each id one 20-step segment at 12 frames per step, meters = px * Ratio."""
    rows = []
    for segment, (frame, agent, x, y) in enumerate(walkers(n_segments, 20, 0, 12, seed)):
        rows.append((frame, agent + 100, x + 20.0, y + 20.0))
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("".join(f"{f} {a:.1f} {x:.6f} {y:.6f}\n" for f, a, x, y in sorted(rows)))


SDD_VIDEOS = ("gates_2", "gates_4", "quad_0")
RATIOS = {"gates_2": 0.037272793, "gates_4": 0.04412268, "quad_0": 0.0430147}


def write_sdd(root: Path) -> None:
    """TrajNet train/test files, the Ratio table, estimated scales, and raw box annotations."""
    header = "File\tDataset\tNr\tVersion\tFeet\tInch\tMeters\tPixel X\tPixel Y\tPixel Dist\tAverage\tDiff\tRatio\n"
    lines = [header]
    for video, ratio in RATIOS.items():
        scene, number = video.split("_")
        for version in "AB":
            lines.append(f"{video}.jpg\t{scene}\t{number}\t{version}\t28\t1\t8.5\t1\t2\t3\t4\t5\t{ratio}\n")
        write_image(root / "raw" / scene / f"video{number}" / "reference.jpg", SDD_IMAGE_PX)
    (root / "H_SDD.txt").write_text("".join(lines))
    scales = {}
    for video, ratio in RATIOS.items():
        scene, number = video.split("_")
        scales.setdefault(scene, []).append(f"   video{number}:\n      scale: {ratio}\n      certainty: 1.0\n")
    (root / "estimated_scales.yaml").write_text("".join(f"{s}:\n" + "".join(v) for s, v in scales.items()))
    write_trajnet_file(root / "trajnet_split" / "train" / "gates_2.txt", 5, 3, RATIOS["gates_2"])
    write_trajnet_file(root / "trajnet_split" / "train" / "gates_4.txt", 4, 4, RATIOS["gates_4"])
    write_trajnet_file(root / "trajnet_split" / "test" / "quad_0.txt", 6, 5, RATIOS["quad_0"])
    for seed, video in enumerate(SDD_VIDEOS):
        scene, number = video.split("_")
        write_sdd_annotations(root / "raw" / scene / f"video{number}" / "annotations.txt", seed)


def write_sdd_annotations(path: Path, seed: int = 0) -> None:
    """Boxes at 30 fps: three short tracks (frames 0..47; one lost stretch, three labels), then five
    long walkers (ids 3..7, ~1 px per frame over 300 frames; id 7 a biker) for 8 + 10 step windows."""
    rows = []
    for track, label in enumerate(("Pedestrian", "Biker", "Car")):
        for frame in range(48):
            lost = int(track == 0 and 24 <= frame < 36)
            x0, y0 = 100 + 10 * track + frame, 200 + 2 * frame
            rows.append(f'{track} {x0} {y0} {x0 + 20} {y0 + 40} {frame} {lost} 0 0 "{label}"\n')
    rng = np.random.default_rng(seed)
    for track in range(3, 8):
        start, heading = rng.uniform(400, 440, 2), rng.uniform(0, 2 * np.pi)  # 300 px from here stays in the image
        velocity = np.array([np.cos(heading), np.sin(heading)])
        label = "Biker" if track == 7 else "Pedestrian"
        for frame in range(24 * (track - 3), 24 * (track - 3) + 300):
            x0, y0 = np.round(start + velocity * (frame - 24 * (track - 3))).astype(int)
            rows.append(f'{track} {x0} {y0} {x0 + 6} {y0 + 10} {frame} 0 0 0 "{label}"\n')
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("".join(rows))


def write_raw_tree(data_raw: Path) -> None:
    """The whole tiny ``data/raw`` tree."""
    write_eth_ucy(data_raw / "eth_ucy")
    write_sdd(data_raw / "sdd")


GENERIC_YAML = """frames_per_step: 1
seconds_per_step: 0.04
units: meters
image: scene.png
homography: H.txt
splits: {train: [rec_a], val: [rec_b], test: [rec_c]}
target_types: [Pedestrian]
"""


def write_generic(root: Path) -> None:
    """A dataset in the generic format (docs/your_own_data.md): three recordings at 25 fps (every video
    frame), walkers interpolated from 0.4 s steps, one of them a Biker (a neighbour, never a target);
    rec_b as Parquet, the others as CSV."""
    root.mkdir(parents=True, exist_ok=True)
    (root / "dataset.yaml").write_text(GENERIC_YAML)
    for seed, recording in enumerate(("rec_a", "rec_b", "rec_c"), start=3):
        rows = np.array(walkers(6, 40, 0, 10, seed=seed))
        tracks = []
        for agent in np.unique(rows[:, 1]):
            own = rows[rows[:, 1] == agent]
            frames = np.arange(own[0, 0], own[-1, 0] + 1)
            tracks += [(int(f), int(agent), x, y, "Biker" if agent == 6 else "Pedestrian")
                       for f, x, y in zip(frames, np.interp(frames, own[:, 0], own[:, 2]), np.interp(frames, own[:, 0], own[:, 3]), strict=True)]
        tracks.sort()
        write_image(root / recording / "scene.png")
        write_homography(root / recording / "H.txt")
        if recording == "rec_b":
            import pandas as pd

            frame = pd.DataFrame(tracks, columns=["frame", "agent_id", "x", "y", "agent_type"])
            frame.to_parquet(root / recording / "tracks.parquet", index=False)
        else:
            lines = "".join(f"{f},{a},{x:.6f},{y:.6f},{t}\n" for f, a, x, y, t in tracks)
            (root / recording / "tracks.csv").write_text("frame,agent_id,x,y,agent_type\n" + lines)
