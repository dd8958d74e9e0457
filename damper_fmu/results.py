"""Result files written atomically: a temporary name in the same folder, then rename.

An interrupted run never leaves a truncated file that looks complete.
"""

from __future__ import annotations

import csv
import json
import os
import tempfile
from contextlib import contextmanager
from pathlib import Path

__all__ = ["atomic_path", "write_csv", "write_json", "save_figure", "finish_figure"]


@contextmanager
def atomic_path(path: Path):
    """Yield a temporary path beside ``path``; rename it to ``path`` on success."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".partial", dir=path.parent)
    os.close(fd)
    try:
        yield Path(tmp)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_csv(path: Path, header: list, rows) -> Path:
    """CSV with a header row; floats written with full precision (repr)."""
    with atomic_path(path) as tmp, open(tmp, "w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(header)
        for row in rows:
            writer.writerow([repr(float(x)) if not isinstance(x, (str, int)) else x
                             for x in row])
    return Path(path)


def write_json(path: Path, data) -> Path:
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(data, indent=2) + "\n")
    return Path(path)


def save_figure(fig, path: Path, **kwargs) -> Path:
    """Save a matplotlib figure atomically (format from ``path``'s suffix)."""
    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format=path.suffix.lstrip("."), **kwargs)
    return path


def finish_figure(fig, path: Path, title: str | None = None, dpi: int = 110,
                  title_size: float | None = None) -> Path:
    """Give ``fig`` its overall title (if any), lay it out, save it atomically to
    ``path`` and close it, so that no figure is left open in a long run."""
    import matplotlib.pyplot as plt

    if title is not None:
        fig.suptitle(title, fontsize=title_size)
    fig.tight_layout()
    save_figure(fig, path, dpi=dpi)
    plt.close(fig)
    return Path(path)
