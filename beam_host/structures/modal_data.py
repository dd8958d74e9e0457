"""The reduced empty structure a modal stepping runs on (Structure.fmu's model and
the host's exact modal step, :mod:`beam_host.solvers.exact_modal`): the modes up to
fmax and the static corrections of the holes', points' and excitation's loads
(:func:`beam_host.structures.reduction.reduce`), as plain lists."""

from __future__ import annotations

import numpy as np

from beam_host.structures.reduction import reduce
from beam_host.structures.structure import assemble

__all__ = ["hole_names", "modal_data", "DEFAULT_FMAX"]

#: The highest frequency [Hz] the modes are kept to, unless the case says.
DEFAULT_FMAX = 450.0


def hole_names(case) -> list:
    """The holes' names: their locations on an imported structure, else H1, H2, ..."""
    return [h.location or f"H{i + 1}" for i, h in enumerate(case.holes)]


def modal_data(case, fmax: float | None = None) -> dict:
    """The reduced empty structure of ``case`` (module docstring), as plain lists.

    Parameters
    ----------
    fmax : float, optional
        The modes kept up to this frequency [Hz] (default the case's, else DEFAULT_FMAX).
    """
    st = assemble(case, "empty")
    fmax = float(fmax or getattr(case.structure, "fmax", None) or DEFAULT_FMAX)
    excitation = st.force_vector(case.excite_point)
    P = np.column_stack([st.holes, st.points, excitation])
    red = reduce(st.K, st.M, (), fmax, loads=P)
    T = red.basis
    Z = T.T @ (st.C0 @ T)
    return {"omega2": red.omega2.tolist(), "damping": (0.5 * (Z + Z.T)).tolist(),
            "holes": (st.holes.T @ T).tolist(), "points": (st.points.T @ T).tolist(),
            "excitation": (excitation @ T).tolist(), "hole_names": hole_names(case),
            "point_names": list(st.point_names), "modes": int(red.modes),
            "fmax": fmax, "excitation_amplitude": 0.0,
            "excitation_frequency": 10.0, "excitation_point": case.excite_name}
