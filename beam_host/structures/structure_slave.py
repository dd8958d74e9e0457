"""The pythonfmu slave of Structure.fmu: a thin FMI adapter around
:class:`beam_host.structures.modal_step.ModalModel` (host-and-cosim.md section 8).

The structure itself (its modal data, the hole and point names) is
``resources/structure.json``, written by ``python -m beam_host export --kind
fmu``; the variables follow from it: inputs ``F_<hole>`` and
``F_excitation`` [N], outputs ``v_<hole>`` [m/s] and ``a_<point>`` [m/s²],
parameters ``excitation_amplitude`` [N], ``excitation_frequency`` [Hz] and
``rigid_mass_<hole>`` [kg], and an initial condition: a free decay of basis
vector ``initial_mode`` (1-based; 0 at rest) at modal velocity
``initial_modal_velocity`` [√kg·m/s]; the output ``energy`` [J] is the energy
stored (for the energy balance of tests/test_structure_fmu.py). Its FMU state
(:mod:`damper_fmu.component.state`) is the parameters, the inputs, the modal
state and the outputs. Standard library only. Inside the FMU this file is the
top-level module ``nopd_structure_slave``, the model is ``nopd_structure_modal``
and the state module ``nopd_structure_state``.
"""

import hashlib
import json
import math
import os
import sys

from pythonfmu import DefaultExperiment, Fmi2Causality, Fmi2Slave, Fmi2Variability, \
    Integer, Real
from pythonfmu.enums import Fmi2Status

try:  # imported as beam_host.structures.structure_slave
    from beam_host.structures.modal_step import ModalModel
    from damper_fmu.component import SavedState
except ImportError:  # the FMU's top-level slave module
    from nopd_structure_modal import ModalModel
    from nopd_structure_state import SavedState

#: The structure's data file in resources/.
DATA = "structure.json"


class Structure(SavedState, Fmi2Slave):
    """A linear structure in modal coordinates, stepped exactly (zero-order hold)."""

    _state_modules = (ModalModel.__module__,)

    author = "NOPD damper project"
    license = "MIT"
    description = ("A reduced linear structure with point forces at its holes: modes plus "
                   "static correction, advanced exactly over each step with the inputs held")
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=2.0, step_size=1e-4)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        with open(os.path.join(str(self.resources), DATA)) as f:
            self._data = data = json.load(f)
        self._holes, self._points = data["hole_names"], data["point_names"]
        self.excitation_amplitude = float(data.get("excitation_amplitude", 0.0))
        self.excitation_frequency = float(data.get("excitation_frequency", 10.0))
        self.initial_mode = 0
        self.initial_modal_velocity = 0.0
        params = [("excitation_amplitude", Real, "Amplitude A of the internal sine "
                   "A sin(2 pi f t) added to F_excitation [N]"),
                  ("excitation_frequency", Real, "Frequency f of the internal sine [Hz]"),
                  ("initial_mode", Integer, "Initial condition: a free decay of basis vector "
                   "k (1-based; 0: at rest)"),
                  ("initial_modal_velocity", Real, "Initial modal velocity of that basis "
                   "vector [sqrt(kg) m/s]")]
        for hole in self._holes:
            setattr(self, f"rigid_mass_{hole}", 0.0)
            params.append((f"rigid_mass_{hole}", Real, f"Mass rigidly attached at {hole} "
                           "[kg] (the paper's model: the powder's mass; the bed, a table: 0)"))
        for name, kind, text in params:
            self.register_variable(kind(name, causality=Fmi2Causality.parameter,
                                        variability=Fmi2Variability.fixed, description=text))
        for name in [f"F_{h}" for h in self._holes] + ["F_excitation"]:
            setattr(self, name, 0.0)
            where = "the excitation point" if name == "F_excitation" else name[2:]
            self.register_variable(Real(
                name, causality=Fmi2Causality.input, variability=Fmi2Variability.continuous,
                description=f"Force on the structure at {where}, along the hole axis [N]"))
        self._out = {"v": [0.0] * len(self._holes), "a": [0.0] * len(self._points),
                     "energy": 0.0}
        for kind, names, text in (("v", self._holes, "Velocity of the structure at {}, along "
                                   "the hole axis [m/s]"),
                                  ("a", self._points, "Acceleration of the structure at {} "
                                   "[m/s2]")):
            for i, where in enumerate(names):
                self.register_variable(Real(
                    f"{kind}_{where}", causality=Fmi2Causality.output,
                    variability=Fmi2Variability.continuous, description=text.format(where),
                    getter=lambda k=kind, i=i: self._out[k][i]))
        self.register_variable(Real(
            "energy", causality=Fmi2Causality.output, variability=Fmi2Variability.continuous,
            description="Energy stored in the structure, kinetic (rigid masses included) "
            "plus strain [J]", getter=lambda: self._out["energy"]))
        self.register_variable(Real(
            "frequency", causality=Fmi2Causality.output, variability=Fmi2Variability.continuous,
            description="The internal sine's frequency, excitation_frequency, for the "
            "dampers' frequency inputs [Hz]", getter=lambda: self.excitation_frequency))
        self._model = None
        self._parameters = [name for name, _, _ in params]
        self._tag = None

    def _saved_names(self) -> tuple:
        inputs = [f"F_{h}" for h in self._holes] + ["F_excitation"]
        return tuple(self._parameters + inputs) + ("_model", "_out")

    def _state_tag(self) -> str:
        """The model and what this FMU was built from: its structure and its code."""
        if self._tag is None:
            digest = hashlib.sha256(json.dumps(self._data, sort_keys=True).encode())
            for module in (__name__, ModalModel.__module__):
                with open(sys.modules[module].__file__, "rb") as f:
                    digest.update(f.read())
            self._tag = f"{type(self).__name__} {digest.hexdigest()[:20]}"
        return self._tag

    def _forces(self):
        return [getattr(self, f"F_{h}") for h in self._holes]

    def _excitation(self, t: float) -> float:
        return self.F_excitation + self.excitation_amplitude * math.sin(
            2.0 * math.pi * self.excitation_frequency * t)

    def _outputs(self, t: float) -> None:
        model = self._model
        self._out = {"v": model.hole_velocities(),
                     "a": model.point_accelerations(self._forces(), self._excitation(t)),
                     "energy": model.energy()}

    def exit_initialization_mode(self):
        d = self._data
        masses = [getattr(self, f"rigid_mass_{h}") for h in self._holes]
        problems = [f"rigid_mass_{h} = {m!r}: >= 0 [kg]" for h, m in zip(self._holes, masses)
                    if not m >= 0.0]
        if not (self.excitation_frequency >= 0.0 and math.isfinite(self.excitation_amplitude)):
            problems.append(f"excitation_frequency = {self.excitation_frequency!r}: >= 0 [Hz]")
        if not 0 <= self.initial_mode <= len(d["omega2"]):
            problems.append(f"initial_mode = {self.initial_mode!r}: 0..{len(d['omega2'])}")
        if problems:
            self.log("; ".join(problems), Fmi2Status.error)
            self._survive_double_release()
            raise ValueError("; ".join(problems))
        self._model = ModalModel(d["omega2"], d["damping"], d["holes"], d["points"],
                                 d["excitation"], masses)
        self._model.ship(d.get("transitions", []), masses)
        if self.initial_mode:
            self._model.set_modal_velocity(self.initial_mode - 1, self.initial_modal_velocity)
        self._outputs(0.0)

    def _survive_double_release(self):
        """pythonfmu 0.7.0 releases the class, this instance and the log queue when
        an exception escapes and again in fmi2FreeInstance, which would crash the
        importer: one extra, unowned reference to each makes the second release
        harmless (as damper_fmu/component/slave.py does; docs/damper-model.md)."""
        import ctypes

        for obj in (type(self), self, self.log_queue):
            ctypes.pythonapi.Py_IncRef(ctypes.py_object(obj))

    def do_step(self, current_time, step_size):
        self._model.step(current_time, step_size, self._forces(), self.F_excitation,
                         self.excitation_amplitude, self.excitation_frequency)
        self._outputs(current_time + step_size)
        return True
