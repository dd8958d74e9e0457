"""Objects that hold something to release (FMU instances, extracted folders,
process pools): a ``with`` block calls their ``close``. Standard library only."""

from __future__ import annotations

__all__ = ["Closing"]


class Closing:
    """Mixin: ``with obj:`` returns ``obj`` and calls ``obj.close()`` on the way out."""

    def close(self) -> None:          # subclasses release their resources here
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
