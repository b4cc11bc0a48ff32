"""`potential-field predict` on user tracks with a trained tiny fold, and its bad-input errors."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest
import yaml

import synthetic
from potential_field.cli import main
from potential_field.models.build import NETWORKS
from potential_field.patches.warp import warp_patches
from potential_field.prediction import user_tracks


@pytest.fixture
def trained(trained_fold: dict) -> dict:
    """The tiny trained ETH fold and a tracks.csv of four walkers in the test's directory."""
    tensors = trained_fold
    Path("params.yaml").write_text(yaml.safe_dump(tensors, sort_keys=False))
    rows = synthetic.walkers(4, 12, 0, 10, seed=7)  # 4 agents, 12 steps each, entering 2 steps apart
    pd.DataFrame(rows, columns=["frame", "agent_id", "x", "y"]).to_csv("tracks.csv", index=False)
    return tensors


def test_predict_writes_k_futures_per_fully_observed_agent(trained: dict) -> None:
    main(["predict", "--tracks", "tracks.csv", "--scene", "eth", "--out", "pred.parquet", "--plot", "pred.png", "--k", "5", "--sampler", "iid"])
    result = pd.read_parquet("pred.parquet")
    # The last frame is agent 4's step 11 (frame 170); the last 8 grid frames are 100..170: agents 3
    # (present 40..150) and 4 (60..170) are not present throughout; 1 and 2 end before 170 too.
    tracks = pd.read_csv("tracks.csv")
    last = tracks.frame.max()
    window = set(range(last - 70, last + 1, 10))
    full = [a for a, g in tracks.groupby("agent_id") if window <= set(g.frame)]
    assert sorted(result.agent_id.unique()) == full
    assert len(result) == len(full) * (5 + 1) * 12
    assert sorted(result["sample"].unique()) == [-1, 0, 1, 2, 3, 4]
    assert result.frame.min() == last + 10 and result.frame.max() == last + 120
    assert Path("pred.png").stat().st_size > 10_000

    # bf16 networks: the same rows, predictions close to the fp32 ones (not equal: bfloat16 arithmetic).
    main(["predict", "--tracks", "tracks.csv", "--scene", "eth", "--out", "pred_bf16.parquet", "--k", "5", "--sampler", "iid", "--precision", "bf16"])
    fast = pd.read_parquet("pred_bf16.parquet")
    assert fast[["agent_id", "sample", "step"]].equals(result[["agent_id", "sample", "step"]])
    gap = ((fast.x - result.x) ** 2 + (fast.y - result.y) ** 2) ** 0.5
    # Measured on this fold (2026-12-23, a CPU without native bf16): mean predictions 0.0045 m apart on average,
    # 0.0074 m at most, growing with the step. bfloat16 keeps 8 significant bits (relative rounding 2^-9 ≈ 0.2 %);
    # a walker covers 5.8 m in the 12 steps (0.48 m per step), so 0.03 m on average (0.5 % of that, ~7× the
    # measured gap) leaves room for another CPU's bf16 kernels while a drift of whole steps fails.
    mean_gap = gap[result["sample"] == -1]
    assert 0.0 < mean_gap.mean() < 0.03 and mean_gap.max() < 0.06  # meters: bf16 really ran, and stays close



def test_predict_warps_its_patches_with_the_configured_border(trained: dict, monkeypatch: pytest.MonkeyPatch) -> None:
    """``patches.<dataset>.border_value`` reaches the prediction's image patches, as it reaches the
    patches stage's (the synthetic walkers' patches stay inside the image, so the fill is watched)."""
    borders: list[int] = []

    def watched(image, image_to_world, world_to_cell, shape, border_value=0):  # noqa: ANN001, ANN202
        borders.append(border_value)
        return warp_patches(image, image_to_world, world_to_cell, shape, border_value)

    monkeypatch.setattr(user_tracks, "warp_patches", watched)
    trained["patches"]["eth_ucy"]["border_value"] = 255
    Path("params.yaml").write_text(yaml.safe_dump(trained, sort_keys=False))
    main(["predict", "--tracks", "tracks.csv", "--scene", "eth", "--out", "pred.parquet", "--k", "1", "--sampler", "iid"])
    assert borders and set(borders) == {255}

def _set_cell(row: int, column: str, value: str) -> None:
    table = pd.read_csv("tracks.csv", dtype=str)
    table.loc[row, column] = value
    table.to_csv("tracks.csv", index=False)


BAD = [
    ("missing_column", lambda: pd.read_csv("tracks.csv").drop(columns="y").to_csv("tracks.csv", index=False), [], "missing columns y"),
    ("non_numeric", lambda: _set_cell(3, "x", "abc"), [], "x 'abc' is not a finite number"),
    ("nan", lambda: _set_cell(2, "y", "nan"), [], "is not a finite number"),
    ("too_short", lambda: pd.read_csv("tracks.csv").groupby("agent_id").head(5).to_csv("tracks.csv", index=False), [], "no agent has all 8 observed steps"),
    ("unknown_scene", lambda: None, ["--scene", "moon"], "unknown scene 'moon'"),
    ("unknown_fold", lambda: None, ["--fold", "mars"], "unknown fold 'mars'"),
    ("missing_tracks", lambda: Path("tracks.csv").unlink(), [], "tracks file is missing"),
]


@pytest.mark.parametrize(("corrupt", "extra", "message"), [b[1:] for b in BAD], ids=[b[0] for b in BAD])
def test_predict_bad_input(trained: dict, capsys, corrupt, extra, message) -> None:
    corrupt()
    args = ["predict", "--tracks", "tracks.csv", "--scene", "eth", "--out", "pred.parquet", *extra]
    if "--scene" in extra:
        args = ["predict", "--tracks", "tracks.csv", "--out", "pred.parquet", *extra]
    with pytest.raises(SystemExit) as exit_info:
        main(args)
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert message in err and err.startswith("error: "), err
    assert not Path("pred.parquet").exists()


@pytest.mark.slow
def test_hydra_multirun_ablations_with_joblib_log_parent_and_children(trained: dict, tmp_path: Path) -> None:
    """Two parallel joblib jobs: both finish, both are MLflow children of the sweep's parent run,
    and the SQLite database passes an integrity check."""
    import os
    import sqlite3
    import subprocess
    import sys

    import mlflow

    from conftest import REPO

    db = Path.cwd() / "sweep_mlflow.db"
    env = {**os.environ, "MLFLOW_TRACKING_URI": f"sqlite:///{db}", "PYTHONPATH": str(REPO)}
    done = subprocess.run(
        [sys.executable, str(REPO / "pipeline" / "sweep.py"), "--multirun", "switch=full,no_social", "fold=eth",
         "hydra/launcher=joblib", "hydra.launcher.n_jobs=2"],
        capture_output=True, text=True, timeout=900, env=env,
    )  # fmt: skip
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    metrics = sorted(Path("outputs/sweeps").glob("*/*/metrics.json"))
    assert len(metrics) == 2
    mlflow.set_tracking_uri(f"sqlite:///{db}")
    runs = mlflow.search_runs(experiment_names=["sweeps"])
    parents = runs[runs["tags.mlflow.parentRunId"].isna()]
    children = runs[runs["tags.mlflow.parentRunId"].notna()]
    assert len(parents) == 1 and len(children) == 2
    assert set(children["tags.mlflow.parentRunId"]) == set(parents.run_id)
    assert set(children["tags.switch"]) == {"full", "no_social"} and children["metrics.val/ADE"].notna().all()
    with sqlite3.connect(db) as connection:
        assert connection.execute("PRAGMA integrity_check").fetchone()[0] == "ok"


@pytest.mark.slow
def test_compiled_networks_give_the_eager_fields() -> None:
    """One torch.compile graph (Inductor, frozen weights: batch norms folded) computes the same fields
    as the eager networks, within float rounding (the full model: every network; one compilation)."""
    import torch

    from conftest import compose_params

    from potential_field.models.build import build_network
    from potential_field.prediction.predictor import FoldNetworks

    params = compose_params()
    torch.manual_seed(0)
    nets = {name: build_network(name, params["model"], (64, 64), 8, 12).eval() for name in NETWORKS}
    for module in (m for net in nets.values() for m in net.modules() if isinstance(m, torch.nn.BatchNorm2d)):
        module.running_mean.uniform_(-0.5, 0.5)  # trained statistics, so folding them is tested
        module.running_var.uniform_(0.5, 2.0)
    batch = {"past_cells": torch.cumsum(torch.rand(5, 8, 2), dim=1) + torch.tensor([16.0, 30.0]),
             "image": torch.rand(5, 3, 64, 64), "neighbour_field": torch.randn(5, 1, 64, 64), "observed_features": torch.rand(5, 19),
             "neighbour_visited": torch.rand(5, 1, 64, 64) > 0.5, "neighbour_states": torch.rand(5, 4, 4) * 30,
             "neighbour_present": torch.rand(5, 4) > 0.3}  # fmt: skip
    eager, compiled = FoldNetworks(nets), FoldNetworks(nets, compiled=True)
    want, got = eager.fields(batch, environment=True, social=True), compiled.fields(batch, environment=True, social=True)
    for name in ("direction", "angle_var", "speed_mean", "speed_var", "force"):
        torch.testing.assert_close(getattr(got, name), getattr(want, name), rtol=1e-4, atol=1e-4)


def test_fold_batch_norms_keeps_every_network_s_outputs() -> None:
    """Folded conv + BN (plain and transposed) give the unfolded outputs within float rounding; no BN is left."""
    import copy

    import torch
    from conftest import compose_params

    from potential_field.models.build import build_network
    from potential_field.prediction.predictor import fold_batch_norms

    params = compose_params()
    torch.manual_seed(0)
    past = torch.cumsum(torch.rand(4, 8, 2), dim=1) + torch.tensor([4.0, 14.0])
    inputs = {"env": (torch.rand(4, 3, 32, 32),), "inertial": (past,), "speed": (torch.rand(4, 1, 32, 32), past, torch.rand(4, 19)),
              "social": ({"neighbour_field": torch.randn(4, 1, 32, 32), "neighbour_visited": torch.rand(4, 1, 32, 32) > 0.5,
                          "neighbour_states": torch.rand(4, 3, 4) * 30, "neighbour_present": torch.ones(4, 3, dtype=torch.bool), "past_cells": past},)}  # fmt: skip
    for name, args in inputs.items():
        net = build_network(name, params["model"], (32, 32), 8, 12).eval()
        norms = [m for m in net.modules() if isinstance(m, torch.nn.BatchNorm2d)]
        assert norms, name
        for module in norms:  # trained statistics and affine parameters, so folding them is tested
            module.running_mean.uniform_(-0.5, 0.5)
            module.running_var.uniform_(0.5, 2.0)
            module.weight.data.uniform_(0.5, 1.5)
            module.bias.data.uniform_(-0.2, 0.2)
        if name == "social":
            torch.nn.init.normal_(net.unet.head.weight)  # its head starts at zero
        with torch.no_grad():
            want = net(*args)
            folded = fold_batch_norms(copy.deepcopy(net))
            got = folded(*args)
        assert not any(isinstance(m, torch.nn.BatchNorm2d) for m in folded.modules()), name
        for w, g in zip(want if isinstance(want, tuple) else (want,), got if isinstance(got, tuple) else (got,), strict=True):
            assert w.abs().max() > 0
            torch.testing.assert_close(g, w, rtol=1e-4, atol=1e-5)
    with pytest.raises(ValueError, match="eval mode"):
        fold_batch_norms(build_network("env", params["model"], (32, 32), 8, 12).train())


def test_predict_on_a_test_window_gives_evaluate_s_pf_prediction(trained_fold: dict) -> None:
    """Parity: ``predict`` on the observed steps of a test window's members rebuilds, from the raw tracks,
    the inputs the label, neighbours and patches stages stored for its target, and gives the mean
    prediction ``evaluate`` scores as ``pf`` for it."""
    import numpy as np
    import pyarrow.parquet as pq

    from potential_field.evaluation.evaluate import model_context, potential_field_predictions, split_files
    from potential_field.geometry.frames import geometry_of

    params = trained_fold
    data_cfg, windows_cfg = params["data"]["eth_ucy"], params["windows"]["eth_ucy"]
    obs_len, steps, frames_per_step = int(windows_cfg["obs_len"]), int(windows_cfg["obs_len"]) + int(windows_cfg["pred_len"]), int(data_cfg["frames_per_step"])
    files = split_files(Path("data/trajectories/eth_ucy_splits.json"), "eth", "test", [])
    data = Path("data")
    context = model_context(Path("models/eth_ucy/eth"), data / "fields/eth_ucy", data / "patches/eth_ucy", data / "neighbours/eth_ucy", files, params, "eth_ucy", models=("full",))
    single, _ = potential_field_predictions(context, {"pf": {"pf": params["sampler"]}}, 20, 0)["pf"]  # the modes sampler: K a multiple of M
    table = pq.read_table("data/windows/eth_ucy.parquet", filters=[("source_file", "in", files)]).to_pandas()
    targets = table[table.is_target].reset_index(drop=True)  # evaluate's order: the window table's targets
    assert len(targets) == len(single) > 3
    networks = user_tracks.fold_networks(Path("models/eth_ucy/eth"), params, "eth_ucy")  # the fine-tuned full model, as `predict` loads it
    compared = 0
    for row in np.linspace(0, len(targets) - 1, 4).astype(int):  # four targets across the file
        target = targets.iloc[row]
        members = table[(table.source_file == target.source_file) & (table.window_id == target.window_id)]
        xy = np.stack(members.xy.to_numpy()).reshape(-1, steps, 2).astype(np.float64)[:, :obs_len]
        present = np.stack(members.present.to_numpy())[:, :obs_len]
        tracks = pd.DataFrame(
            [(step * frames_per_step, agent, *xy[m, step]) for m, agent in enumerate(members.agent_id) for step in range(obs_len) if present[m, step]],
            columns=["frame", "agent_id", "x", "y"],
        )
        scene = user_tracks.Scene.read(Path(data_cfg["root"]) / target.scene / data_cfg["image"],
                                       Path(data_cfg["root"]) / target.scene / data_cfg["homography"], data_cfg, "eth_ucy")  # fmt: skip
        window = user_tracks.observed_window(user_tracks.check_tracks(tracks, data_cfg, "eth_ucy", Path("window"), None), obs_len, frames_per_step, Path("window"))
        agents, futures = user_tracks.predict_tracks(
            window, scene.image, scene.image_to_world, networks, geometry_of(params["fields"]["eth_ucy"]), params["fields"]["eth_ucy"], 20, 0,
            8, float(data_cfg["seconds_per_step"]), int(params["model"]["social"]["max_neighbours"]), params["sampler"],
            int(windows_cfg["pred_len"]), int(params["patches"]["eth_ucy"]["border_value"]),
        )  # fmt: skip
        mean = futures[list(agents).index(target.agent_id), 0]
        # Measured on the tiny fold (2026-12-23): at most 1.4e-6 m apart, the float32 rounding of the stored
        # inputs (windows, agent frames) against predict's float64; 1e-5 m still fails any real difference.
        np.testing.assert_allclose(mean, single[row], rtol=0, atol=1e-5)
        compared += 1
    assert compared == 4
