"""Each trained fold as a registered MLflow pyfunc model: loaded in a fresh process it predicts what
`potential-field predict` writes, on the default scene and on another one; bad input is one error line;
registering again adds a version only when the checkpoints, the config or the package's code changed."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import mlflow
import numpy as np
import pandas as pd
import pytest
import torch

import synthetic
from potential_field.cli import main
from potential_field.errors import InputError
from potential_field.evaluation import dashboard
from conftest import REPO
from potential_field.prediction import mlflow_model
from potential_field.prediction.mlflow_model import (
    CODE_TAG, COMMIT_TAG, EXPERIMENT, HASH_TAG, package_code_hash, prediction_config, register_fold_model, register_folds, source_commit,
)  # fmt: skip
from potential_field.prediction.user_tracks import Scene, fold_networks, predict_dataframe
from potential_field.tracking import tracking_uri

# In a fresh interpreter, as a user would: the latest version on the default scene, another scene as
# params and as load-time model_config, and bad input (agents with too few observed steps).
LOAD_AND_PREDICT = textwrap.dedent("""
    import json, sys
    import mlflow, pandas as pd
    tracks, other = pd.read_csv("tracks.csv"), {"image": sys.argv[1], "homography": sys.argv[2]}
    model = mlflow.pyfunc.load_model("models:/potential-field-eth/latest")
    model.predict(tracks, params={"k": 20, "seed": 3}).to_parquet("pyfunc.parquet")
    model.predict(tracks, params={"k": 20, "seed": 3, **other}).to_parquet("pyfunc_params_scene.parquet")
    errors = []
    for bad in (tracks.groupby("agent_id").head(5), tracks.assign(x=tracks.x.where(tracks.index != 3))):
        try:
            model.predict(bad)
        except Exception as exc:
            errors.append(f"{type(exc).__name__}: {exc}")
    configured = mlflow.pyfunc.load_model("models:/potential-field-eth/1", model_config=other)
    configured.predict(tracks, params={"k": 20, "seed": 3}).to_parquet("pyfunc_config_scene.parquet")
    print(json.dumps(errors))
""")


@pytest.fixture
def fold(trained_fold: dict) -> dict:
    """The tiny trained ETH fold, tracks.csv of four walkers, and other_H.txt: the ETH scene's
    homography moved by 1.5 m (another scene for the same image)."""
    rows = synthetic.walkers(4, 12, 0, 10, seed=7)
    pd.DataFrame(rows, columns=["frame", "agent_id", "x", "y"]).to_csv("tracks.csv", index=False)
    synthetic.write_homography(Path("other_H.txt"), synthetic.H_IMG2WORLD + np.array([[0, 0, 1.5], [0, 0, 0], [0, 0, 0]]))
    return trained_fold


def test_the_registered_model_predicts_what_the_command_writes(fold: dict, warm_graph_cache: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert register_folds(fold, Path("models")) == {"eth": "1"}
    out = capsys.readouterr().out
    assert "register: models:/potential-field-eth/1" in out
    assert "register: skipped fold trajnet: models/sdd/trajnet/env.ckpt is missing" in out
    image = "data/raw/eth_ucy/eth/reference.png"
    exported = ["--runtime", "onnxruntime"]  # the registered model runs its exported graph, as the command does with this
    main(["predict", "--tracks", "tracks.csv", "--scene", "eth", "--out", "cli.parquet", "--k", "20", "--seed", "3", *exported])
    main(["predict", "--tracks", "tracks.csv", "--image", image, "--homography", "other_H.txt", "--fold", "eth",
          "--out", "cli_other.parquet", "--k", "20", "--seed", "3", *exported])  # fmt: skip
    done = subprocess.run([sys.executable, "-c", LOAD_AND_PREDICT, str(Path(image).resolve()), str(Path("other_H.txt").resolve())],
                          capture_output=True, text=True, timeout=120, env={**os.environ, "MLFLOW_TRACKING_URI": tracking_uri()})  # fmt: skip
    assert done.returncode == 0, done.stderr[-3000:]
    cli, other = pd.read_parquet("cli.parquet"), pd.read_parquet("cli_other.parquet")
    for name, want in (("pyfunc", cli), ("pyfunc_params_scene", other), ("pyfunc_config_scene", other)):
        got = pd.read_parquet(f"{name}.parquet")
        assert got.dtypes.equals(want.dtypes) and got[["agent_id", "sample", "step", "frame"]].equals(want[["agent_id", "sample", "step", "frame"]])
        np.testing.assert_allclose(got[["x", "y"]].to_numpy(), want[["x", "y"]].to_numpy(), rtol=0, atol=1e-6, err_msg=name)
    assert not np.allclose(cli[["x", "y"]].to_numpy(), other[["x", "y"]].to_numpy(), rtol=0, atol=1e-6)  # the scene counts
    assert json.loads(done.stdout.strip().splitlines()[-1]) == [
        "MlflowException: error: model_input: no agent has all 8 observed steps up to frame 100; need at least 8 per agent",
        "MlflowException: error: model_input: x nan is not a finite number",
    ]

    # The shared function on a DataFrame, with only the logged config and the torch networks: the command's
    # table within the exported graph's parity (1e-4 m).
    config = prediction_config(fold, "eth_ucy")
    scene = Scene.read(Path(image), Path("data/raw/eth_ucy/eth/H_img2world_uv.txt"), config["data"]["eth_ucy"], "eth_ucy")
    networks = fold_networks(Path("models/eth_ucy/eth"), config, "eth_ucy")
    table = predict_dataframe(pd.read_csv("tracks.csv"), scene, networks, config, "eth_ucy", 20, 3, config["sampler"]).to_pandas()
    assert table[["agent_id", "sample", "step", "frame"]].equals(cli[["agent_id", "sample", "step", "frame"]])
    np.testing.assert_allclose(table[["x", "y"]].to_numpy(), cli[["x", "y"]].to_numpy(), rtol=0, atol=1e-4)
    with pytest.raises(InputError, match=r"^params\.k: needs at least one sample, got 0$"):
        predict_dataframe(pd.read_csv("tracks.csv"), scene, networks, config, "eth_ucy", 0, 3, config["sampler"])
    assert config["sampler"]["name"] == "modes" and config["model"]["modes"]["count"] == 20
    with pytest.raises(InputError, match=r"^params\.k: the modes sampler draws K in multiples of the model's 20 learned modes \(model\.modes\.count\), got 4; "):
        predict_dataframe(pd.read_csv("tracks.csv"), scene, networks, config, "eth_ucy", 4, 3, config["sampler"])


def test_registering_again_adds_a_version_only_for_changed_content(fold: dict, warm_graph_cache: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    def register() -> str:
        return register_fold_model("eth", "eth_ucy", "eth_ucy", fold, Path("models"))

    assert register() == "1" and register() == "1"
    checkpoint = Path("models/eth_ucy/eth/finetuned/full.ckpt")
    state = torch.load(checkpoint, map_location="cpu", weights_only=True)
    name = next(key for key, value in state["state_dict"].items() if value.is_floating_point())
    state["state_dict"][name] += 1e-3  # retrained: other weights
    torch.save(state, checkpoint)
    assert register() == "2" and register() == "2"
    fold["eval"]["batch_size"] = 7  # a config the prediction reads
    assert register() == "3"
    fold["train"]["common"]["batch_size"] = 3  # one it does not read: the same model
    assert register() == "3"
    monkeypatch.setattr(mlflow_model, "package_code_hash", lambda: "0" * 64)  # the same files and config, other code
    assert register() == "4" and register() == "4"
    client = mlflow.MlflowClient(tracking_uri())
    versions = sorted(client.search_model_versions("name = 'potential-field-eth'"), key=lambda v: int(v.version))
    assert len({v.tags[HASH_TAG] for v in versions}) == 4 and all(v.tags["fold"] == "eth" for v in versions)
    assert [v.tags[CODE_TAG] for v in versions] == [package_code_hash()] * 3 + ["0" * 64]
    head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=REPO, capture_output=True, text=True, check=True).stdout.strip()
    assert {v.tags[COMMIT_TAG] for v in versions} == {head}
    runs = client.search_runs([client.get_experiment_by_name(EXPERIMENT).experiment_id])
    assert len(runs) == 4 and {r.info.run_name for r in runs} == {"eth_ucy/eth"}
    assert {r.data.tags[CODE_TAG] for r in runs} == {package_code_hash(), "0" * 64}


def test_the_code_hash_follows_the_python_files_and_the_commit_the_checkout(tmp_path: Path) -> None:
    """Any .py byte or name counts, other files do not; outside a git checkout there is no commit."""
    package = tmp_path / "pkg"
    (package / "sub").mkdir(parents=True)
    (package / "a.py").write_text("x = 1\n")
    (package / "sub" / "b.py").write_text("y = 2\n")
    first = package_code_hash(package)
    assert len(first) == 64 and package_code_hash(package) == first
    (package / "notes.txt").write_text("not code")
    assert package_code_hash(package) == first
    (package / "sub" / "b.py").write_text("y = 3\n")
    assert package_code_hash(package) != first
    (package / "sub" / "b.py").write_text("y = 2\n")
    (package / "sub" / "b.py").rename(package / "sub" / "c.py")
    assert package_code_hash(package) != first
    assert source_commit(tmp_path) is None
    subprocess.run(["git", "init", "-q", str(tmp_path)], check=True)
    subprocess.run(["git", "-C", str(tmp_path), "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-q", "--allow-empty", "-m", "m"], check=True)
    head = subprocess.run(["git", "-C", str(tmp_path), "rev-parse", "HEAD"], capture_output=True, text=True, check=True).stdout.strip()
    assert source_commit(package) == head and len(head) == 40


def test_register_command_and_the_dashboard(fold: dict, warm_graph_cache: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """`potential-field register --fold eth`, an unknown fold as one error line, and the dashboard's step
    after logging the committed metrics (`make repro`): every trained fold, the others skipped."""
    main(["register", "--fold", "eth"])
    assert capsys.readouterr().out.strip().splitlines()[-1] == "register: models:/potential-field-eth/1"
    with pytest.raises(SystemExit) as exit_info:
        main(["register", "--fold", "mars"])
    assert exit_info.value.code == 2 and capsys.readouterr().err == f"error: --fold: unknown fold 'mars' (known: {', '.join(fold['evaluations'])})\n"
    for name, spec in fold["evaluations"].items():
        Path(f"metrics/{spec['benchmark']}/{name}.json").parent.mkdir(parents=True, exist_ok=True)
        Path(f"metrics/{spec['benchmark']}/{name}.json").write_text(json.dumps({"cvm": {"ADE": 0.5, "FDE": 1.0}}))
    dashboard.main([])
    out = capsys.readouterr().out
    assert f"dashboard: {len(fold['evaluations'])} evaluate run(s) logged" in out and "register: models:/potential-field-eth/1" in out
    assert "register: skipped fold trajnet" in out


def test_a_model_config_from_an_older_package_is_refused_in_one_line() -> None:
    import yaml

    params = yaml.safe_load((REPO / "params.yaml").read_text())
    config = mlflow_model.prediction_config(params, "eth_ucy")
    mlflow_model.check_prediction_config(config, "eth_ucy")  # today's config passes
    del config["patches"]  # what a version registered before the patch border was recorded holds
    with pytest.raises(InputError, match=r"^config artifact: has no 'patches.eth_ucy.border_value': .*register it again"):
        mlflow_model.check_prediction_config(config, "eth_ucy")
    with pytest.raises(InputError, match=r"has no 'fields.sdd_trajnet'"):
        mlflow_model.check_prediction_config(mlflow_model.prediction_config(params, "eth_ucy"), "sdd_trajnet")
