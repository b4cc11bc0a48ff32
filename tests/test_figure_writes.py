"""``plotting.fields.save``: a picture is written whole or not at all, and errors name the picture."""

from __future__ import annotations

import errno
import os
from pathlib import Path

import matplotlib.pyplot as plt
import pytest
from matplotlib.figure import Figure

from potential_field.errors import OutputError
from potential_field.plotting.fields import save


def _figure() -> Figure:
    fig, ax = plt.subplots(figsize=(2, 2))
    ax.plot([0, 1], [0, 1])
    return fig


def test_a_write_that_fails_midway_leaves_the_previous_picture_whole(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    target = tmp_path / "pictures" / "a.png"
    save(_figure(), target)
    before = target.read_bytes()
    assert before.startswith(b"\x89PNG\r\n\x1a\n")

    def cut_short(self: Figure, path: object, **_: object) -> None:
        Path(path).write_bytes(b"\x89PNG\r\n")  # what the write left before the disk filled up  # type: ignore[arg-type]
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(Figure, "savefig", cut_short)
    with pytest.raises(OutputError, match="no space left on device") as caught:
        save(_figure(), target)
    assert caught.value.source == str(target)
    assert target.read_bytes() == before  # the previous picture, whole
    assert sorted(p.name for p in target.parent.iterdir()) == ["a.png"]  # no temporary left behind


def test_a_picture_that_cannot_be_drawn_names_its_path(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    def refused(self: Figure, path: object, **_: object) -> None:
        raise PermissionError(errno.EACCES, os.strerror(errno.EACCES))

    monkeypatch.setattr(Figure, "savefig", refused)
    target = tmp_path / "b.png"
    with pytest.raises(OutputError, match="permission denied"):
        save(_figure(), target)
    assert list(tmp_path.iterdir()) == []
    assert plt.get_fignums() == []  # closed either way
