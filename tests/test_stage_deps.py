"""Every DVC stage declares the code it runs: the stage script and every module it imports.

A module missing from a stage's ``deps`` is a silent reproducibility hole: editing it would change
the stage's output without DVC rerunning the stage. The imports are read statically (``ast``) and
followed through the ``potential_field`` and ``pipeline`` packages, functions' local imports included.
"""

import ast
import re
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = {"potential_field": ROOT / "src" / "potential_field", "pipeline": ROOT / "pipeline"}


def module_file(name: str) -> Path | None:
    """The file of a first-party module (package ``__init__`` or module file), else None."""
    top, *rest = name.split(".")
    if top not in PACKAGES:
        return None
    base = PACKAGES[top].joinpath(*rest)
    for candidate in (base.with_suffix(".py"), base / "__init__.py"):
        if candidate.is_file():
            return candidate
    return None


def imported_modules(path: Path) -> set[str]:
    """Dotted names a file imports (``from a.b import c`` yields a.b and a.b.c)."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
            names |= {f"{node.module}.{alias.name}" for alias in node.names}
    return names


def code_closure(entry: str) -> set[Path]:
    """Files of ``entry`` and of every first-party module it reaches, parent packages included."""
    seen: set[Path] = set()
    todo = [entry]
    while todo:
        name = todo.pop()
        parts = name.split(".")
        for i in range(1, len(parts) + 1):
            path = module_file(".".join(parts[:i]))
            if path is not None and path not in seen:
                seen.add(path)
                todo.extend(imported_modules(path))
    return seen


def runs_code(path: Path) -> bool:
    """False for a package marker that holds only its docstring."""
    body = ast.parse(path.read_text()).body
    return any(not (isinstance(node, ast.Expr) and isinstance(node.value, ast.Constant)) for node in body)


def stages() -> list[tuple[str, str, list[str]]]:
    """(stage name, entry module, literal deps) of every stage of dvc.yaml."""
    spec = yaml.safe_load((ROOT / "dvc.yaml").read_text())["stages"]
    found = []
    for name, stage in spec.items():
        body = stage.get("do", stage)
        match = re.match(r"python -m ([\w.]+)", body["cmd"])
        if match:
            found.append((name, match.group(1), [d for d in body.get("deps", []) if "${" not in str(d)]))
    return found


@pytest.mark.parametrize(("stage", "entry", "deps"), stages(), ids=[s[0] for s in stages()])
def test_stage_deps_cover_imported_code(stage: str, entry: str, deps: list[str]) -> None:
    covered = [(ROOT / d).resolve() for d in deps]
    missing = sorted(
        str(path.relative_to(ROOT))
        for path in code_closure(entry)
        if runs_code(path)
        if not any(path == dep or dep in path.parents for dep in covered)
    )
    assert not missing, f"stage {stage} runs code it does not declare in dvc.yaml deps: {missing}"
