"""The pythonfmu slave: a thin FMI adapter around :class:`DamperCore`.

It registers the variables of ``interface``, builds the validated
parameters at ``exitInitializationMode`` and delegates each ``doStep``.
Inside the FMU this file is the top-level module
``nopd_particle_damper_slave`` and the physics is the package
``nopd_particle_damper`` (a copy of this package's standard-library modules),
so that it cannot collide with other FMUs' modules or the host's.
"""

from pythonfmu import DefaultExperiment, Fmi2Causality, Fmi2Slave, Fmi2Variability, \
    Integer, Real, String
from pythonfmu.enums import Fmi2Status

try:  # imported as damper_fmu.component.slave
    from . import __version__
    from .dynamics import StepRejected, make_core
    from .interface import CALCULATED, INPUTS, OUTPUTS, PARAMETERS, SWITCHES
    from .model import DamperParameters
    from .state import SavedState
    from .table import TableError, read_table
except ImportError:  # the FMU's top-level slave module
    from nopd_particle_damper import __version__
    from nopd_particle_damper.dynamics import StepRejected, make_core
    from nopd_particle_damper.interface import CALCULATED, INPUTS, OUTPUTS, PARAMETERS, \
        SWITCHES
    from nopd_particle_damper.model import DamperParameters
    from nopd_particle_damper.state import SavedState
    from nopd_particle_damper.table import TableError, read_table

#: The table embedded by ``python -m damper_fmu build --table`` (in resources/).
EMBEDDED_TABLE = "table.csv"
#: The package the physics is imported from here (its classes make the state).
PHYSICS = make_core.__module__.rpartition(".")[0]


class ParticleDamper(SavedState, Fmi2Slave):
    """One powder-filled hole: equivalent viscous damping split bottom/wall.

    Its FMU state (:mod:`.state`) is the parameters, the inputs and the core:
    estimators, bed, wall history and table alike.
    """

    _state_modules = (PHYSICS,)

    author = "NOPD damper project"
    license = "MIT"
    version = __version__
    description = ("Non-obstructive particle damper, Lei & Wu gas-solid flow model with "
                   "Janssen bottom/wall split (errata-corrected); one instance per hole")
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=1.0, step_size=1e-3)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        defaults = DamperParameters()
        for name in DamperParameters.names():
            setattr(self, name, getattr(defaults, name))
            kind = String if name in DamperParameters.strings() else \
                Integer if name in SWITCHES else Real
            self.register_variable(kind(
                name, causality=Fmi2Causality.parameter,
                variability=Fmi2Variability.fixed, description=PARAMETERS[name][1]))
        for name, (_, start, text) in INPUTS.items():
            setattr(self, name, start)
            self.register_variable(Real(
                name, causality=Fmi2Causality.input,
                variability=Fmi2Variability.continuous, description=text))
        self._core = make_core(defaults, INPUTS["frequency"][1])
        for name, (_, text) in OUTPUTS.items():
            self.register_variable(Real(
                name, causality=Fmi2Causality.output,
                variability=Fmi2Variability.continuous, description=text,
                getter=lambda n=name: getattr(self._core.outputs, n)))
        for name, (_, text) in CALCULATED.items():
            self.register_variable(Real(
                name, causality=Fmi2Causality.calculatedParameter,
                variability=Fmi2Variability.fixed, description=text,
                getter=lambda n=name: getattr(self._core, n)))

    def exit_initialization_mode(self):
        try:
            params = DamperParameters(
                **{n: getattr(self, n) for n in DamperParameters.names()})
        except ValueError as err:
            # pythonfmu reports a raised exception as fmi2Fatal; the message
            # names the variable, its value and the allowed range.
            self.log(str(err), Fmi2Status.error)
            self._survive_double_release()
            raise
        try:
            table = self._table(params) if params.bed_model == 2 else None
            core = make_core(params, self.frequency, table)
        except ValueError as err:           # TableError, or a table made for another hole
            self.log(str(err), Fmi2Status.error)
            self._survive_double_release()
            raise
        self._core = core
        for message in core.pop_warnings():
            self.log(message, Fmi2Status.warning)
        for message in params.warnings():
            self.log(message, Fmi2Status.warning)

    def _saved_names(self) -> tuple:
        return tuple(DamperParameters.names()) + tuple(INPUTS) + ("_core",)

    def _state_tag(self) -> str:
        """The model and what it was built from (BUILD_ID beside the physics in the
        FMU; the package's version when run from the source tree)."""
        tag = getattr(type(self), "_tag", None)
        if tag is None:
            import os
            import sys

            here = os.path.dirname(os.path.abspath(sys.modules[make_core.__module__].__file__))
            try:
                with open(os.path.join(here, "BUILD_ID")) as f:
                    build = f.read().strip()
            except OSError:
                build = f"source {__version__}"
            tag = type(self)._tag = f"{type(self).__name__} {build}"
        return tag

    def _table(self, params):
        """bed_model 2's table: ``table_file``, else the one embedded in resources/."""
        if params.table_file:
            return read_table(params.table_file)
        import os

        embedded = os.path.join(str(getattr(self, "resources", "") or ""), EMBEDDED_TABLE)
        if not os.path.isfile(embedded):
            raise TableError("bed_model = 2 needs a table: set table_file, or build the FMU "
                             "with python -m damper_fmu build --table CSV")
        return read_table(embedded)

    def _survive_double_release(self):
        """Work around pythonfmu 0.7.0 releasing its objects twice after a fatal.

        Its C++ side drops its references to the class, this instance and the
        log queue when an exception escapes, and drops them again in
        fmi2FreeInstance. One extra, unowned reference to each makes the
        second release harmless (freeInstance after a fatal would otherwise
        crash the importer); without freeInstance it costs one leaked instance.
        """
        import ctypes

        for obj in (type(self), self, self.log_queue):
            ctypes.pythonapi.Py_IncRef(ctypes.py_object(obj))

    def do_step(self, current_time, step_size):
        try:
            self._core.step(current_time, step_size, self.velocity, self.frequency)
        except StepRejected as err:
            self.log(str(err), Fmi2Status.error)
            return False
        for message in self._core.pop_warnings():
            self.log(message, Fmi2Status.warning)
        return True
