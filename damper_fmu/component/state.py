"""FMU state for the pythonfmu slaves: fmi2GetFMUstate, fmi2SetFMUstate and their
serialization, of the whole internal state (damper-model.md section 7).

pythonfmu 0.7 calls four hooks of the slave: ``_get_fmu_state`` (a Python object
the importer holds as its ``fmi2FMUstate``), ``_set_fmu_state``, and, on the
class, ``_fmu_state_to_bytes`` and ``_fmu_state_from_bytes``. Its own versions
save only the registered variables' values, so that the estimators, the bed and
the filters of a damper, or a structure's modal state, would not come back.
:class:`SavedState` replaces them: a state is a :class:`Snapshot`, the pickle of
every attribute the slave names in :meth:`SavedState._saved_names` (the
parameters, the inputs and the model object), taken at once. Restoring unpickles
a fresh copy, so that one state can be set back any number of times and every
continuation is bit for bit the one after the ``get`` (floats pickle exactly).

Serialized, a state is ``MAGIC``, the slave's tag (the model's name and the
digest of what the FMU was built from, :meth:`SavedState._state_tag`), a NUL and
the pickle. The FMU's binary (``damper_fmu/packaging/native/trampoline.c``) refuses bytes
without ``MAGIC`` and the model's name with ``fmi2Error`` before Python sees
them; here a tag of another build, or a pickle that does not load, is refused at
``fmi2SetFMUstate`` (``fmi2Error``, the instance unchanged). Only the FMU's own
classes and plain data are unpickled (:class:`_OwnClasses`): bytes that name any
other callable are refused, never run. Standard library and pythonfmu only.
"""

from __future__ import annotations

import pickle

from pythonfmu.enums import Fmi2Status

__all__ = ["MAGIC", "Snapshot", "SavedState", "StateError"]

#: The first bytes of a serialized state (the trampoline checks them too).
MAGIC = b"NOPD-FMU-STATE\x00"
#: pickle's protocol: 4 is read by every CPython >= 3.4 the FMU may run in.
PROTOCOL = 4
#: Built-in types a state may hold beside the FMU's own classes.
_BUILTINS = frozenset({"complex", "set", "frozenset", "list", "dict", "tuple", "float",
                       "int", "bool", "str", "bytes", "bytearray", "slice", "range"})


class StateError(ValueError):
    """A state that cannot be set: not this FMU's, or damaged; the message says which."""


class Snapshot:
    """One saved state: the slave's tag and the pickle of its attributes.

    Immutable once taken, so that the importer may set it back many times.
    ``problem`` holds why deserialized bytes are not a state (``None`` if they are).
    """

    __slots__ = ("tag", "payload", "problem")

    def __init__(self, tag: str, payload: bytes, problem: str | None = None):
        self.tag, self.payload, self.problem = tag, payload, problem


class _OwnClasses(pickle.Unpickler):
    """An unpickler that builds only the FMU's own classes and plain data."""

    def __init__(self, data: bytes, modules: tuple):
        import io

        super().__init__(io.BytesIO(data))
        self._modules = modules

    def find_class(self, module, name):
        if module == "builtins" and name in _BUILTINS:
            return super().find_class(module, name)
        if any(module == m or module.startswith(m + ".") for m in self._modules):
            return super().find_class(module, name)
        raise pickle.UnpicklingError(f"{module}.{name} is not one of the FMU's classes")


class SavedState:
    """fmi2Get/SetFMUstate and serialization for an ``Fmi2Slave`` (mixed in first).

    A slave defines :meth:`_saved_names` (the attributes that make its state) and
    :meth:`_state_tag`; ``_state_modules`` are the packages its state's classes
    come from (the only ones unpickled).
    """

    _state_modules: tuple = ()

    def _saved_names(self) -> tuple:
        raise NotImplementedError

    def _state_tag(self) -> str:
        raise NotImplementedError

    def _get_fmu_state(self) -> Snapshot:
        values = {name: getattr(self, name) for name in self._saved_names()}
        return Snapshot(self._state_tag(), pickle.dumps(values, protocol=PROTOCOL))

    def _set_fmu_state(self, state) -> None:
        try:
            values = self._restored(state)
        except StateError as err:
            # pythonfmu reports a raised exception as fmi2Fatal (its only error
            # path for these calls) and releases its objects: survive that. The
            # FMU's binary sees this error message (it names fmi2SetFMUstate) and
            # returns fmi2Error: the instance is unchanged and may step on.
            self.log(str(err), Fmi2Status.error)
            self._survive_double_release()
            raise
        for name, value in values.items():
            setattr(self, name, value)

    def _restored(self, state) -> dict:
        """The attributes of ``state``, unpickled afresh; StateError if it is not ours."""
        if not isinstance(state, Snapshot):
            raise StateError(f"{type(self).__name__} FMU: fmi2SetFMUstate got "
                             f"{type(state).__name__}, not a state of this FMU")
        if state.problem is not None:
            raise StateError(f"{type(self).__name__} FMU: fmi2SetFMUstate: {state.problem}")
        if state.tag != self._state_tag():
            raise StateError(f"{type(self).__name__} FMU: fmi2SetFMUstate: the state is of "
                             f"{state.tag!r}, this FMU is {self._state_tag()!r} (a state "
                             "is set back only into the build that took it)")
        try:
            values = _OwnClasses(state.payload, self._state_modules).load()
        except Exception as err:          # damaged or foreign bytes: never run them
            raise StateError(f"{type(self).__name__} FMU: fmi2SetFMUstate: the state does "
                             f"not load ({type(err).__name__}: {err})") from None
        missing = set(self._saved_names()) - set(values) if isinstance(values, dict) else {"*"}
        if missing:
            raise StateError(f"{type(self).__name__} FMU: fmi2SetFMUstate: the state lacks "
                             f"{', '.join(sorted(missing))}")
        return values

    @staticmethod
    def _fmu_state_to_bytes(state: Snapshot) -> bytes:
        return MAGIC + state.tag.encode("utf-8") + b"\x00" + state.payload

    @staticmethod
    def _fmu_state_from_bytes(data: bytes) -> Snapshot:
        # Never raises: pythonfmu would report fmi2Fatal for any exception here and
        # cannot tell the instance; the problem is reported by fmi2SetFMUstate.
        if not data.startswith(MAGIC) or b"\x00" not in data[len(MAGIC):]:
            return Snapshot("", b"", f"{len(data)} bytes that are not a serialized state "
                            "of this FMU")
        tag, _, payload = data[len(MAGIC):].partition(b"\x00")
        try:
            return Snapshot(tag.decode("utf-8"), payload)
        except UnicodeDecodeError:
            return Snapshot("", b"", "a serialized state with a damaged tag")
