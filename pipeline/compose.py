"""Compose conf/ into params.yaml exactly as `dvc exp run` does (for `make params` and the drift test)."""

import argparse
from pathlib import Path

from dvc.utils.hydra import compose_and_dump


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("overrides", nargs="*", help="Hydra overrides, as for `dvc exp run -S`")
    parser.add_argument("--out", type=Path, default=Path("params.yaml"))
    args = parser.parse_args(argv)
    compose_and_dump(args.out, str(Path("conf").resolve()), None, "config", str(Path.cwd()), args.overrides)


if __name__ == "__main__":
    main()
