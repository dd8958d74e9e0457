"""Result files written atomically: a temporary name in the same folder, then rename.
Standard library only (the host's figures are the host's: ``beam_host.reports.plots``).

An interrupted run never leaves a truncated file that looks complete. The
files get the mode an ordinary ``open`` would give them (0666 less the
umask: 0644 under the usual 022), so that a colleague or an FMI tool running
as another user can read them. :func:`check_output_dir` tells, before any
work, whether a results folder can be written.
"""

from __future__ import annotations

import csv
import json
import os
import tempfile
from contextlib import contextmanager
from pathlib import Path

__all__ = ["atomic_path", "write_csv", "write_json", "check_output_dir", "OutputError",
           "file_mode", "output_lock", "LOCK_NAME"]

#: The lock file a command that writes into a folder as it goes holds there.
LOCK_NAME = ".nopd.lock"


class OutputError(ValueError):
    """A results folder that cannot be written: names the option, the path and why."""


def file_mode() -> int:
    """The permission bits a new file gets here: 0o666 less the process's umask."""
    try:        # Linux: read it without changing it (os.umask is the only setter)
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return 0o666 & ~int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return 0o666 & ~mask


def check_output_dir(path, option: str = "--out") -> Path:
    """``path`` if it is, or can be made, a folder this process can write into;
    else :class:`OutputError` naming ``option``, the path and why. Nothing is
    left behind: a folder made for the check is removed again (the writers
    make it when they write)."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise OutputError(f"{option} = '{path}': a file, not a folder (name a folder to "
                          "write the results into)")
    made = []
    probe = path
    while not probe.exists():
        made.append(probe)
        if probe.parent == probe:
            break
        probe = probe.parent
    if not probe.is_dir():
        raise OutputError(f"{option} = '{path}': '{probe}' is a file, not a folder")
    try:
        for folder in reversed(made):
            folder.mkdir()
        fd, tmp = tempfile.mkstemp(prefix=".write-test.", dir=path)
        os.close(fd)
        os.unlink(tmp)
    except OSError as err:
        raise OutputError(f"{option} = '{path}': cannot be written "
                          f"({err.strerror or err})") from None
    finally:
        for folder in made:
            try:
                folder.rmdir()
            except OSError:
                pass
    return path


@contextmanager
def output_lock(path, option: str = "--out"):
    """Hold ``path``'s lock (``LOCK_NAME`` in it, an exclusive ``flock``) while the
    block runs: a second command writing into the same folder at once gets an
    :class:`OutputError` naming ``option`` instead of overwriting the first's
    results. The lock goes with the process (a killed run holds none)."""
    import fcntl

    path = Path(path)
    path.mkdir(parents=True, exist_ok=True)
    fh = open(path / LOCK_NAME, "a+")
    try:
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            fh.seek(0)
            holder = fh.read().strip() or "another process"
            raise OutputError(f"{option} = '{path}': {holder} is writing into it now; wait "
                              "for it to finish, or give another folder") from None
        fh.seek(0)
        fh.truncate()
        fh.write(f"process {os.getpid()}\n")
        fh.flush()
        yield path
    finally:
        fh.close()


@contextmanager
def atomic_path(path: Path):
    """Yield a temporary path beside ``path``; rename it to ``path`` on success."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".partial", dir=path.parent)
    os.close(fd)
    try:
        yield Path(tmp)
        os.chmod(tmp, file_mode())        # mkstemp makes 0600: give the usual mode
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_csv(path: Path, header: list, rows, comments=()) -> Path:
    """CSV with a header row; floats written with full precision (repr), None as
    an empty cell (a value that does not apply). ``comments`` come first, each line
    as ``# text``."""
    with atomic_path(path) as tmp, open(tmp, "w", newline="") as fh:
        for line in comments:
            fh.write(f"# {line}\n")
        writer = csv.writer(fh)
        writer.writerow(header)
        for row in rows:
            writer.writerow(["" if x is None else x if isinstance(x, (str, int))
                             else repr(float(x)) for x in row])
    return Path(path)


def write_json(path: Path, data) -> Path:
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(data, indent=2) + "\n")
    return Path(path)
