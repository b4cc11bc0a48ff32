"""Hydra multirun (not a DVC stage): evaluation-time switches on the DVC-trained, fine-tuned networks.

    python -m pipeline.sweep --multirun switch=inertial,no_social,full \\
        fold=eth,hotel,univ,zara1,zara2 hydra/launcher=joblib hydra.launcher.n_jobs=2

Reads models/ and data/ (run `dvc repro` first); writes only to outputs/sweeps/ (git-ignored).
"""

from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf

from potential_field.evaluation.sweep import run_ablation_job


@hydra.main(version_base="1.3", config_path="../conf", config_name="sweep")
def main(cfg: DictConfig) -> float:
    hydra_cfg = HydraConfig.get()
    params = OmegaConf.to_container(cfg, resolve=True)
    sweep_dir = Path(hydra_cfg.sweep.dir) if hydra_cfg.mode.name == "MULTIRUN" else None
    results = run_ablation_job(params, cfg.fold, cfg.switch.method, Path(hydra_cfg.runtime.output_dir), sweep_dir)
    print(f"{cfg.fold} {cfg.switch.name}: {results}")
    return float(results.get("ADE", float("nan")))


if __name__ == "__main__":
    main()
