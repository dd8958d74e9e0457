"""The errors a user's input raises, each naming the thing, its value and what is
allowed; the CLI turns them into one line and exit status 2."""

from __future__ import annotations

__all__ = ["InputError", "CaseError", "DataFileError", "no_extra"]


class InputError(ValueError):
    """A value the user gave that is not allowed: names it, its value and what is allowed."""

    def __init__(self, name: str, value: object, allowed: str):
        self.name, self.value, self.allowed = name, value, allowed
        super().__init__(f"{name} = {value!r}: {allowed}")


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
