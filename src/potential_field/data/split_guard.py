"""The committed split files decide what every fold trains and tests on; ingest must not change one silently.

``data/trajectories/<dataset>_splits.json`` is committed (DVC ``cache: false, persist: true``, so DVC
leaves it in place when it reruns ingest). A data change can reshuffle the seeded SDD video split, that is
the test set, so a split that would differ from the committed one stops ingest with what changed, unless
``data.<dataset>.regenerate_splits`` asks for the new one. A missing file (a fresh project) is written.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from potential_field.errors import InputError
from potential_field.paths import readable_file

SHOWN = 5  # file names listed per change; the rest are counted


def _names(names: list[str]) -> str:
    shown = ", ".join(names[:SHOWN])
    return shown if len(names) <= SHOWN else f"{shown} and {len(names) - SHOWN} more"


def split_changes(old: dict[str, Any], new: dict[str, dict[str, list[str]]]) -> list[str]:
    """What turns the committed splits ``old`` into ``new``: one phrase per fold or split that differs."""
    changes = []
    for fold in sorted(set(old) | set(new)):
        if fold not in new:
            changes.append(f"fold {fold!r} would be removed")
        elif fold not in old:
            changes.append(f"fold {fold!r} is new")
        elif not isinstance(old[fold], dict):
            changes.append(f"fold {fold!r} is not a mapping of splits in the committed file")
        else:
            for split in sorted(set(old[fold]) | set(new[fold])):
                where = f"{fold}/{split}"
                before, after = old[fold].get(split), new[fold].get(split)
                if after is None:
                    changes.append(f"{where} would be removed")
                elif before is None:
                    changes.append(f"{where} is new ({_names(after)})")
                elif not isinstance(before, list):
                    changes.append(f"{where} is not a list of files in the committed file")
                elif before != after:
                    gains = sorted(set(after) - set(map(str, before)))
                    loses = sorted(set(map(str, before)) - set(after))
                    parts = [f"gains {_names(gains)}"] * bool(gains) + [f"loses {_names(loses)}"] * bool(loses)
                    changes.append(f"{where} {' and '.join(parts) or 'is reordered'}")
    return changes


def guard_split_file(path: Path, splits: dict[str, dict[str, list[str]]], regenerate: bool, key: str) -> None:
    """Stop unless ``splits`` may be written to ``path``: the file is missing, holds the same splits, or
    ``regenerate`` (the param ``key``) is set. Runs before ingest writes anything."""
    if not path.exists() and not path.is_symlink():
        return
    if not path.is_file():
        raise InputError(path, "split file is not a regular file")
    if regenerate:
        return
    hint = f"set {key}: true to rewrite it"
    try:
        committed = json.loads(readable_file(path).read_text(encoding="utf-8"))  # of a bounded size
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, RecursionError) as exc:  # RecursionError: nested past the parser's depth
        raise InputError(path, f"cannot compare with the committed split file ({exc}); {hint}") from None
    if not isinstance(committed, dict):
        raise InputError(path, f"the committed split file is not a mapping of folds; {hint}")
    new = json.loads(json.dumps(splits))  # the content as it would be written and read back
    changes = split_changes(committed, new)
    if changes:
        raise InputError(path, f"the committed split would change: {'; '.join(changes)}; {hint} (committed results used the old one)")
