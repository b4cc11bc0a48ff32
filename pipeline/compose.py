"""Compose conf/ into params.yaml exactly as `dvc exp run` does (for `make params` and the drift test).

A bad override (an unknown key, a group option that does not exist, an interpolation that cannot be
resolved) or a composed value the schema rejects (`potential_field.params_schema`: a wrong type, a
value out of range) is one ``error: conf: ...`` line (``error: conf: <key>: <why>`` for a value), exit
code 2, and params.yaml is left as it was. Every file of conf/ is read first as any YAML of the project
is (`potential_field.config.read_yaml`), so one whose aliases expand enormously stops before Hydra walks
it; the composed config is then counted with its interpolations expanded (`potential_field.interpolations`) before
anything resolves them, so interpolations that expand enormously (in conf/ or in an override) stop too.
"""

import argparse
import tempfile
from pathlib import Path
from typing import NoReturn

from dvc.utils.hydra import compose_and_dump, load_hydra_plugins
from hydra import compose as hydra_compose
from hydra import initialize_config_dir
from hydra.errors import HydraException
from omegaconf import DictConfig
from omegaconf.errors import OmegaConfBaseException

from potential_field.config import MAX_YAML_NODES, read_params, read_yaml, run_stage, validate_params
from potential_field.data.atomic import write_text
from potential_field.errors import InputError
from potential_field.interpolations import check_interpolations


COMPOSE_ERRORS = (HydraException, OmegaConfBaseException, ValueError)  # ValueError: Hydra's check of a group's value (`eval=3`)


def compose(overrides: list[str], out: Path, conf_dir: Path = Path("conf")) -> None:
    """Compose ``conf_dir`` with ``overrides``, validate the result against the schema, then write ``out`` atomically."""
    for path in sorted(conf_dir.rglob("*.yaml")):
        read_yaml(path)
    try:
        config = unresolved(overrides, conf_dir)
    except COMPOSE_ERRORS as exc:
        raise _conf_error(exc, conf_dir, overrides) from None
    check_interpolations(config, conf_dir, MAX_YAML_NODES, "the composed config ")  # before `compose_and_dump` resolves it
    with tempfile.TemporaryDirectory() as tmp:
        composed = Path(tmp) / out.name  # DVC picks the format from the suffix
        try:
            compose_and_dump(composed, str(conf_dir.resolve()), None, "config", str(Path.cwd()), overrides)
        except COMPOSE_ERRORS as exc:
            raise _conf_error(exc, conf_dir, overrides) from None
        validate_params(read_params(composed), conf_dir)
        write_text(composed.read_text(), out)


def _conf_error(exc: Exception, conf_dir: Path, overrides: list[str]) -> InputError:
    """Hydra's or OmegaConf's error as the one line naming conf/; Hydra's bare ValueError names no override, so they are listed."""
    if isinstance(exc, HydraException | OmegaConfBaseException):
        return InputError(conf_dir, str(exc))
    return InputError(conf_dir, f"{exc} (in the overrides {' '.join(overrides)})")


def unresolved(overrides: list[str], conf_dir: Path) -> DictConfig:
    """``conf_dir`` composed with ``overrides`` as `compose_and_dump` composes it, its interpolations not resolved."""
    load_hydra_plugins(str(Path.cwd()))
    with initialize_config_dir(str(conf_dir.resolve()), version_base=None):
        return hydra_compose(config_name="config", overrides=overrides)


class _Parser(argparse.ArgumentParser):
    """argparse whose errors (an override argparse takes for an option, such as ``-m``; ``--out`` without a
    path) are the one ``error: conf: ...`` line, not its usage and message on two lines."""

    def error(self, message: str) -> NoReturn:
        raise InputError("conf", message)


def main(argv: list[str] | None = None) -> None:
    parser = _Parser(description=__doc__)
    parser.add_argument("overrides", nargs="*", help="Hydra overrides, as for `dvc exp run -S`")
    parser.add_argument("--out", type=Path, default=Path("params.yaml"))
    args = parser.parse_args(argv)
    compose(args.overrides, args.out)


if __name__ == "__main__":
    run_stage(main)
