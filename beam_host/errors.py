"""The errors a user's input raises, each naming the thing, its value and what is
allowed (the CLI turns them into one line and exit status 2), and the checked
reading of users' tables that raises them."""

from __future__ import annotations

import csv

__all__ = ["InputError", "CaseError", "DataFileError", "no_extra", "read_csv"]


class InputError(ValueError):
    """A value the user gave that is not allowed: names it, its value and what is allowed."""

    def __init__(self, name: str, value: object, allowed: str):
        self.name, self.value, self.allowed = name, value, allowed
        # a value not given at all is named by its field alone
        super().__init__(f"{name}: {allowed}" if value is None else f"{name} = {value!r}: "
                         f"{allowed}")


class CaseError(InputError):
    """A case field that is wrong (``name`` is the field's dotted path in the file)."""


class DataFileError(InputError):
    """A bad data file (a measurement, a mode-shape table, a matrix): names the
    file and, where they apply, the row and the column."""

    def __init__(self, path, row: int | None, column: str | None, problem: str):
        where = str(path) + (f", row {row}" if row is not None else "") \
            + (f", column {column!r}" if column is not None else "")
        self.path, self.row, self.column = path, row, column
        self.name, self.value, self.allowed = str(path), row, problem
        ValueError.__init__(self, f"{where}: {problem}")


def no_extra(table: dict, where: str, known) -> None:
    """``table`` is a table with no key outside ``known`` (else a CaseError naming it)."""
    if not isinstance(table, dict):
        raise CaseError(where, table, "must be a table")
    for key in table:
        if key not in known:
            raise CaseError(f"{where}.{key}" if where else key, table[key],
                            f"unknown field; allowed: {', '.join(sorted(known))}")


def read_csv(path, check_header, error=DataFileError) -> tuple:
    """(header, rows) of a user's CSV file. The file is read and
    ``check_header(header)`` called (``[]`` for an empty file; it raises on a bad
    header) at once; ``rows`` then yields (row number, cells) as the caller goes,
    numbered as in the file (the header is row 1), cells stripped, blank rows
    skipped, and raises ``error`` naming the file and the row at a row of another
    width than the header, or at the end if there was no data row."""
    try:
        with open(path, newline="") as fh:
            table = list(csv.reader(fh))
    except OSError as err:
        raise error(path, None, None, f"cannot be read ({err.strerror})") from None
    header = [c.strip() for c in table[0]] if table else []
    check_header(header)

    def rows():
        count = 0
        for i, raw in enumerate(table[1:], start=2):
            if not any(c.strip() for c in raw):
                continue
            if len(raw) != len(header):
                raise error(path, i, None, f"{len(raw)} fields, the header has {len(header)}")
            count += 1
            yield i, [c.strip() for c in raw]
        if not count:
            raise error(path, 2, None, "no data rows")

    return header, rows()
