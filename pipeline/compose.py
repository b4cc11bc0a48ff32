"""Compose conf/ into params.yaml exactly as `dvc exp run` does (for `make params` and the drift test).

A bad override (an unknown key, a group option that does not exist) or a composed value the schema
rejects (`potential_field.params_schema`: a wrong type, a value out of range) is one
``error: conf: ...`` line (``error: conf: <key>: <why>`` for a value), exit code 2, and params.yaml
is left as it was. Every file of conf/ is read first as any YAML of the project is
(`potential_field.config.read_yaml`), so one whose aliases expand enormously stops before Hydra walks it.
"""

import argparse
import tempfile
from pathlib import Path

from dvc.utils.hydra import compose_and_dump
from hydra.errors import HydraException
from omegaconf.errors import OmegaConfBaseException

from potential_field.config import read_params, read_yaml, run_stage, validate_params
from potential_field.data.atomic import write_text
from potential_field.errors import InputError


def compose(overrides: list[str], out: Path, conf_dir: Path = Path("conf")) -> None:
    """Compose ``conf_dir`` with ``overrides``, validate the result against the schema, then write ``out`` atomically."""
    for path in sorted(conf_dir.rglob("*.yaml")):
        read_yaml(path)
    with tempfile.TemporaryDirectory() as tmp:
        composed = Path(tmp) / out.name  # DVC picks the format from the suffix
        try:
            compose_and_dump(composed, str(conf_dir.resolve()), None, "config", str(Path.cwd()), overrides)
        except (HydraException, OmegaConfBaseException) as exc:
            raise InputError(conf_dir, str(exc)) from None
        validate_params(read_params(composed), conf_dir)
        write_text(composed.read_text(), out)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("overrides", nargs="*", help="Hydra overrides, as for `dvc exp run -S`")
    parser.add_argument("--out", type=Path, default=Path("params.yaml"))
    args = parser.parse_args(argv)
    compose(args.overrides, args.out)


if __name__ == "__main__":
    run_stage(main)
