"""A simply supported rectangular plate as test data: closed-form modes, and a
finite-difference model written in the import formats.

Kirchhoff plate, bending stiffness D = E t^3 / (12 (1 - nu^2)), mass per area
rho t. Simply supported on all edges (Navier): modes
phi_mn = 2 / sqrt(rho t a b) sin(m pi x / a) sin(n pi y / b) (mass-normalised),
omega_mn = sqrt(D / (rho t)) ((m pi / a)^2 + (n pi / b)^2).

The finite-difference model on an nx x ny grid of interior nodes (spacing
hx = a / (nx + 1), hy = b / (ny + 1)) is K = D hx hy L^2, M = rho t hx hy I,
L the five-point Dirichlet Laplacian: L^2 with w = 0 on the edges is the
simply supported plate exactly (w = 0 and w'' = 0), so its eigenvalues are
the closed form's with lambda_m = (4 / hx^2) sin^2(m pi / (2 (nx + 1))) in
place of (m pi / a)^2: second-order convergent.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import scipy.io
import scipy.sparse

#: An aluminium plate 1.2 m x 0.8 m x 20 mm (about 52 kg).
PLATE = dict(a=1.2, b=0.8, t=0.02, E=70e9, nu=0.33, rho=2700.0)


def rigidity(E, t, nu, **_) -> float:
    return E * t ** 3 / (12 * (1 - nu ** 2))


def closed_form_modes(count: int, a, b, t, E, nu, rho) -> list:
    """The ``count`` lowest (f [Hz], m, n) of the simply supported plate."""
    c = math.sqrt(rigidity(E, t, nu) / (rho * t))
    pairs = [(c * ((m * math.pi / a) ** 2 + (n * math.pi / b) ** 2) / (2 * math.pi), m, n)
             for m in range(1, 40) for n in range(1, 40)]
    return sorted(pairs)[:count]


def shape(m: int, n: int, x, y, a, b, t, rho, **_):
    return 2.0 / math.sqrt(rho * t * a * b) * np.sin(m * math.pi * x / a) \
        * np.sin(n * math.pi * y / b)


def fd_matrices(nx: int, ny: int, a, b, t, E, nu, rho) -> tuple:
    """(K, M) sparse of the finite-difference plate, DOF index i + nx j at
    x = (i + 1) hx, y = (j + 1) hy."""
    hx, hy = a / (nx + 1), b / (ny + 1)

    def lap(n, h):
        return scipy.sparse.diags([-np.ones(n - 1), 2 * np.ones(n), -np.ones(n - 1)],
                                  [-1, 0, 1]) / h ** 2

    L = scipy.sparse.kron(scipy.sparse.identity(ny), lap(nx, hx)) \
        + scipy.sparse.kron(lap(ny, hy), scipy.sparse.identity(nx))
    L = L.tocsr()
    K = (rigidity(E, t, nu) * hx * hy) * (L @ L)
    M = scipy.sparse.identity(nx * ny, format="csr") * (rho * t * hx * hy)
    return K.tocsr(), M


def fd_frequencies(count: int, nx: int, ny: int, a, b, t, E, nu, rho) -> np.ndarray:
    """The finite-difference plate's exact eigenfrequencies [Hz] (closed form)."""
    c = math.sqrt(rigidity(E, t, nu) / (rho * t))
    hx, hy = a / (nx + 1), b / (ny + 1)
    lx = 4 / hx ** 2 * np.sin(np.arange(1, nx + 1) * math.pi / (2 * (nx + 1))) ** 2
    ly = 4 / hy ** 2 * np.sin(np.arange(1, ny + 1) * math.pi / (2 * (ny + 1))) ** 2
    return np.sort((c * (lx[:, None] + ly[None, :])).ravel())[:count] / (2 * math.pi)


def node(x: float, y: float, nx: int, ny: int, a, b, **_) -> int:
    """The DOF of the grid node nearest (x, y)."""
    i = int(round(x / (a / (nx + 1)))) - 1
    j = int(round(y / (b / (ny + 1)))) - 1
    return min(max(i, 0), nx - 1) + nx * min(max(j, 0), ny - 1)


def hole_grid(count: int, a, b, **_) -> list:
    """``count`` hole centres spread over the plate (a jittered grid, fixed)."""
    cols = int(math.ceil(math.sqrt(count * a / b)))
    rows = int(math.ceil(count / cols))
    pts = [((c + 0.5 + 0.17 * ((r * 7 + c * 3) % 5 - 2) / 2) * a / cols,
            (r + 0.5 + 0.13 * ((r * 3 + c * 5) % 5 - 2) / 2) * b / rows)
           for r in range(rows) for c in range(cols)]
    return pts[:count]


POINTS = {"P1": (0.23, 0.17), "P2": (0.61, 0.33), "P3": (0.97, 0.59), "P4": (0.41, 0.66)}


def write_matrices_case(folder, nx: int, ny: int, holes: int, fmax: float = 450.0,
                        damping: bool = False, plate=PLATE) -> Path:
    """The FD plate with ``holes`` tungsten holes as M.mtx, K.mtx (C.mtx),
    locations.csv and case.toml in ``folder``; returns the case file."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    K, M = fd_matrices(nx, ny, **plate)
    scipy.io.mmwrite(folder / "K.mtx", K, symmetry="symmetric")
    scipy.io.mmwrite(folder / "M.mtx", M, symmetry="symmetric")
    rows = [(f"H{k + 1}", node(x, y, nx, ny, **plate))
            for k, (x, y) in enumerate(hole_grid(holes, **plate))]
    rows += [(name, node(x, y, nx, ny, **plate)) for name, (x, y) in POINTS.items()]
    with open(folder / "locations.csv", "w") as fh:
        fh.write("location,dof\n" + "".join(f"{n},{d}\n" for n, d in rows))
    extra = ""
    if damping:   # Rayleigh-like, given as a matrix: 1e-3 M + 1e-6 K
        scipy.io.mmwrite(folder / "C.mtx", (1e-3 * M + 1e-6 * K).tocsr(), symmetry="symmetric")
        extra = 'damping = "C.mtx"\n'
    text = ('[structure]\nkind = "matrices"\nmass = "M.mtx"\nstiffness = "K.mtx"\n'
            f'locations = "locations.csv"\nfmax = {fmax}\n{extra}\n'
            f'[measurement]\npoints = {list(POINTS)!r}\n\n'
            '[excitation]\npoint = "P3"\n\n'
            '[damping]\nzeta = 0.005\nmodes = [1, 4]\n\n'
            + "".join(f'[[holes]]\nlocation = "H{k + 1}"\ndiameter = 0.010\ndepth = 0.012\n\n'
                      for k in range(holes)))
    (folder / "case.toml").write_text(text.replace("'", '"'))
    return folder / "case.toml"
