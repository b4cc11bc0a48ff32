"""The library's import graph reads like the pipeline: every subpackage (or top-level module) of
``potential_field`` imports only from the ones below it in ``LAYERS``, there is no cycle between
them nor between any two modules, and the library never imports the stage scripts in ``pipeline/``.

Imports are read statically (``ast``), top-level and function-local ones alike, relative ones resolved.
"""

from __future__ import annotations

from graphlib import CycleError, TopologicalSorter
from pathlib import Path

import pytest

from pipeline.dvc_yaml import imported_modules

PACKAGE = Path(__file__).resolve().parents[1] / "src" / "potential_field"

# Bottom to top: a unit may import only units of the layers to its left. The instruction-set pin (isa) below
# everything: entry points import it before any library loads numpy. Infrastructure next (errors, paths,
# the optional keys' defaults, the params schema, the interpolation count, config and its generated docs, the ingest package `data` with its atomic writers,
# MLflow tracking, the stage cost records, the hash of the package's code), then the pipeline's order: windows -> fields (on the
# geometry of the agent frame) -> patches -> samples (torch datasets over the field and patch shards)
# -> models -> prediction -> training and evaluation, peers that never import each other (evaluation
# reads the stored samples, not the training stack) -> the figures and the command line on top.
LAYERS: list[str | tuple[str, ...]] = [
    "isa", "errors", "paths", "optional_keys", "params_schema", "interpolations", "config", "params_docs", "data", "tracking", "stage_records", "code_hash",
    "windows", "geometry", "fields", "patches", "samples", "models", "prediction", ("training", "evaluation"),
    "training_sweep", "plotting", "cli",
]  # fmt: skip


def layer_of(layers: list[str | tuple[str, ...]]) -> dict[str, int]:
    """Unit -> its layer's index (peers in one tuple share it)."""
    return {name: i for i, layer in enumerate(layers) for name in ((layer,) if isinstance(layer, str) else layer)}


def module_name(path: Path) -> str:
    """Dotted name of a file under the package (a package's ``__init__`` is the package itself)."""
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imports(path: Path) -> set[str]:
    """Absolute dotted names a file imports (``pipeline.dvc_yaml.imported_modules``, the reader that
    writes dvc.yaml's code deps): ``from a import b`` yields a and a.b, relative ones resolved."""
    return imported_modules(path, module_name(path))


def unit(name: str) -> str | None:
    """The layer unit of a first-party dotted name (``potential_field.fields.store`` -> fields)."""
    parts = name.split(".")
    return parts[1] if parts[0] == "potential_field" and len(parts) > 1 else None


def edges() -> dict[tuple[str, str], set[str]]:
    """(importing unit, imported unit) -> the files behind that edge."""
    found: dict[tuple[str, str], set[str]] = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        source = unit(module_name(path))
        for target in filter(None, map(unit, imports(path))):
            if source and target != source:
                found.setdefault((source, target), set()).add(str(path.relative_to(PACKAGE)))
    return found


def against_the_order(found: dict[tuple[str, str], set[str]], layers: list[str | tuple[str, ...]]) -> list[str]:
    """Each edge that imports a unit of its own layer or above (or one with no layer)."""
    rank = layer_of(layers)
    return sorted(
        f"{source} imports {target} ({', '.join(sorted(files))})"
        for (source, target), files in found.items()
        if rank.get(target, len(layers)) >= rank.get(source, -1)
    )


def module_edges() -> dict[tuple[str, str], set[str]]:
    """(importing module, imported module) -> the importing file, for every first-party module a file
    names (``from a import b`` counts a.b only where b is a module)."""
    modules = {module_name(path): path for path in PACKAGE.rglob("*.py")}
    found: dict[tuple[str, str], set[str]] = {}
    for name, path in sorted(modules.items()):
        for target in imports(path) & modules.keys():
            if target != name:
                found.setdefault((name, target), set()).add(str(path.relative_to(PACKAGE)))
    return found


def cycle(found: dict[tuple[str, str], set[str]]) -> list[str]:
    """One import cycle between units (or modules), as the path around it, or [] when there is none."""
    graph: dict[str, set[str]] = {}
    for source, target in found:
        graph.setdefault(source, set()).add(target)
    try:
        tuple(TopologicalSorter(graph).static_order())
    except CycleError as error:
        return list(error.args[1])
    return []


def units() -> set[str]:
    return {p.name for p in PACKAGE.iterdir() if p.is_dir() and (p / "__init__.py").exists()} | {
        p.stem for p in PACKAGE.glob("*.py") if p.stem != "__init__"
    }


def test_every_unit_has_a_declared_layer() -> None:
    declared = set(layer_of(LAYERS))
    assert units() == declared, f"declare these in LAYERS: {sorted(units() - declared)}; gone: {sorted(declared - units())}"


def pipeline_imports() -> list[str]:
    """Each library file's import of the stage scripts' package ``pipeline``."""
    return sorted(
        f"{path.relative_to(PACKAGE)}: {name}"
        for path in PACKAGE.rglob("*.py")
        for name in imports(path)
        if name.split(".")[0] == "pipeline"
    )


def test_the_library_never_imports_pipeline() -> None:
    assert not pipeline_imports()


def test_no_cycle_between_subpackages() -> None:
    assert not cycle(edges()), f"import cycle between subpackages: {' -> '.join(cycle(edges()))}"


def test_no_cycle_between_modules() -> None:
    """Also within a subpackage: a module cycle works only through function-local imports, in one order."""
    assert not cycle(module_edges()), f"import cycle between modules: {' -> '.join(cycle(module_edges()))}"


def test_imports_follow_the_layer_order() -> None:
    assert not against_the_order(edges(), LAYERS)


def test_the_checks_catch_an_upward_import_and_a_cycle() -> None:
    upward = {("fields", "windows"): {"fields/label.py"}, ("evaluation", "training"): {"evaluation/evaluate.py"}}
    assert against_the_order(upward, LAYERS) == ["evaluation imports training (evaluation/evaluate.py)"]
    assert against_the_order({("fields", "newpkg"): {"fields/a.py"}}, LAYERS) == ["fields imports newpkg (fields/a.py)"]
    assert cycle(upward) == []
    assert set(cycle({("a", "b"): set(), ("b", "c"): set(), ("c", "a"): set()})) == {"a", "b", "c"}


@pytest.mark.parametrize(
    ("source", "expected"),
    [
        ("import potential_field.fields.store\n", {"potential_field.fields.store"}),
        ("def f():\n    from potential_field.training import run\n", {"potential_field.training", "potential_field.training.run"}),
        ("from .. import errors\n", {"potential_field", "potential_field.errors"}),
        ("from .store import load_array\n", {"potential_field.fields.store", "potential_field.fields.store.load_array"}),
        ("def f():\n    import pipeline.train\n", {"pipeline.train"}),
    ],
)
def test_the_reader_sees_local_and_relative_imports(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, source: str, expected: set[str]
) -> None:  # fmt: skip
    """What the checks rely on: function-local imports count, relative ones resolve to the package."""
    root = tmp_path / "potential_field"
    (root / "fields").mkdir(parents=True)
    (root / "fields" / "label.py").write_text(source)
    monkeypatch.setitem(globals(), "PACKAGE", root)
    assert imports(root / "fields" / "label.py") == expected
    assert pipeline_imports() == (["fields/label.py: pipeline.train"] if "pipeline" in source else [])


def test_the_module_check_sees_a_cycle_inside_a_subpackage(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Two modules of one subpackage importing each other (one inside a function) are a cycle; a name
    imported from a module is not a module."""
    root = tmp_path / "potential_field"
    (root / "evaluation").mkdir(parents=True)
    (root / "evaluation" / "__init__.py").write_text("")
    (root / "evaluation" / "a.py").write_text("from potential_field.evaluation.b import helper\n")
    (root / "evaluation" / "b.py").write_text("def helper():\n    from .a import other\n")
    monkeypatch.setitem(globals(), "PACKAGE", root)
    assert module_edges() == {("potential_field.evaluation.a", "potential_field.evaluation.b"): {"evaluation/a.py"},
                              ("potential_field.evaluation.b", "potential_field.evaluation.a"): {"evaluation/b.py"}}  # fmt: skip
    assert set(cycle(module_edges())) == {"potential_field.evaluation.a", "potential_field.evaluation.b"}
    (root / "evaluation" / "b.py").write_text("def helper():\n    pass\n")
    assert cycle(module_edges()) == []
