"""The example generic dataset: ETH/UCY's Zara recordings re-expressed at their native 25 fps.

The SGAN files hold ``frame agent x y`` every 10 video frames (0.4 s, meters). Each agent's track is
interpolated linearly onto every video frame between two consecutive rows (frames_per_step 1, 0.04 s),
so reading the dataset back resamples it to 0.4 s and must give the SGAN rows again. zara01 is written
as CSV, zara02 and zara03 as Parquet (with an agent_type column), each with its view's image and
homography; ``dataset.yaml`` splits train zara02, val zara03, test zara01.

    python -m potential_field.data.generic_example --out data/raw/zara_generic
"""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from potential_field.data.atomic import atomic_directory
from potential_field.data.text_table import read_text_table

SOURCE = Path("data/raw/eth_ucy")
SGAN_FILES = Path("sgan_splits/raw/all_data")  # in SOURCE
SGAN_FRAMES_PER_ROW = 10  # SGAN rows are every 10 video frames
VIEWS = {"zara01": "zara1", "zara02": "zara2", "zara03": "zara1"}  # as data.eth_ucy.scenes
CSV_RECORDINGS = ("zara01",)
IMAGE, HOMOGRAPHY = "reference.png", "H_img2world_uv.txt"
CSV_DECIMALS = 6  # 5e-7 m at most: the round trip holds within 1e-5 m
DATASET_YAML = f"""\
# ETH/UCY Zara at 25 fps, in the generic dataset format (written by potential_field.data.generic_example).
frames_per_step: 1
seconds_per_step: 0.04
units: meters
image: {IMAGE}
homography: {HOMOGRAPHY}
splits: {{train: [zara02], val: [zara03], test: [zara01]}}
target_types: [Pedestrian]
"""


def every_frame(frame: np.ndarray, agent_id: np.ndarray, xy: np.ndarray, frames_per_row: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rows every ``frames_per_row`` frames -> rows on every frame, linear between an agent's consecutive
    rows ``frames_per_row`` apart (a longer gap stays a gap). Returns frame, agent_id (F,), xy (F, 2),
    sorted by (frame, agent_id); the input rows' values are kept exactly."""
    order = np.lexsort((frame, agent_id))
    frame, agent_id, xy = frame[order], agent_id[order], xy[order]
    joined = (np.diff(agent_id) == 0) & (np.diff(frame) == frames_per_row)  # (R-1,) segments to fill
    start = np.flatnonzero(joined)
    offset = np.arange(1, frames_per_row)  # the frames strictly inside a segment
    inner_frame = (frame[start][:, None] + offset).ravel()
    weight = np.tile(offset / frames_per_row, len(start))[:, None]
    begin, end = np.repeat(xy[start], len(offset), axis=0), np.repeat(xy[start + 1], len(offset), axis=0)
    out_frame = np.concatenate([frame, inner_frame])
    out_agent = np.concatenate([agent_id, np.repeat(agent_id[start], len(offset))])
    out_xy = np.concatenate([xy, begin + weight * (end - begin)])
    by_frame = np.lexsort((out_agent, out_frame))
    return out_frame[by_frame], out_agent[by_frame], out_xy[by_frame]


def write_recording(folder: Path, recording: str, source: Path) -> None:
    """One recording's tracks file, image and homography, from the ETH/UCY folder ``source``."""
    table = read_text_table(source / SGAN_FILES / f"crowds_{recording}.txt", ncols=4)
    xy = np.stack([table.numeric(2, "x"), table.numeric(3, "y")], axis=1)
    frame, agent_id, xy = every_frame(table.integer(0, "frame"), table.integer(1, "agent id"), xy, SGAN_FRAMES_PER_ROW)
    folder.mkdir()
    if recording in CSV_RECORDINGS:
        rows = [f"{f},{a},{x:.{CSV_DECIMALS}f},{y:.{CSV_DECIMALS}f}" for f, a, (x, y) in zip(frame, agent_id, xy, strict=True)]
        (folder / "tracks.csv").write_text("frame,agent_id,x,y\n" + "\n".join(rows) + "\n")
    else:
        tracks = pa.table(
            {
                "frame": pa.array(frame, pa.int64()),
                "agent_id": pa.array(agent_id, pa.int64()),
                "x": pa.array(xy[:, 0], pa.float64()),
                "y": pa.array(xy[:, 1], pa.float64()),
                "agent_type": pa.array(["Pedestrian"] * len(frame), pa.string()),
            }
        )
        pq.write_table(tracks, folder / "tracks.parquet", compression="zstd", compression_level=19)
    for name in (IMAGE, HOMOGRAPHY):
        shutil.copyfile(source / VIEWS[recording] / name, folder / name)


def write_example(out: Path, source: Path = SOURCE) -> None:
    """Write the whole example dataset to ``out`` (replaced only once complete) from the ETH/UCY folder
    ``source``; a README.md already in ``out`` is kept."""
    readme = (out / "README.md").read_bytes() if (out / "README.md").is_file() else None
    with atomic_directory(out) as tmp:
        (tmp / "dataset.yaml").write_text(DATASET_YAML)
        for recording in VIEWS:
            write_recording(tmp / recording, recording, source)
        if readme is not None:
            (tmp / "README.md").write_bytes(readme)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True, help="the dataset folder to write (replaced)")
    args = parser.parse_args(argv)
    write_example(args.out)
    print(f"wrote {args.out}: {', '.join(VIEWS)}")


if __name__ == "__main__":
    main()
