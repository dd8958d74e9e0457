"""A linear structure in modal coordinates, advanced exactly over a step with its
inputs held (zero-order hold). Standard library only: it runs inside
Structure.fmu (host-and-cosim.md section 8).

The model, in a mass-normalised basis T of the empty structure (Tᵀ M T = I,
Tᵀ K T = Λ = diag(ω_k²): its modes below a cutoff and the static correction
of the truncated ones, ``beam_host.structures.reduction``)::

    (I + Φ_hᵀ diag(m) Φ_h) q̈ + Z q̇ + Λ q = Φ_hᵀ F_h + φ_e (F_e + A sin 2πf t)

with Φ_h (holes × r) the holes' attachment vectors, φ_e the excitation's,
Z = Tᵀ C0 T the structural damping and m the rigid masses at the holes.
The outputs are the holes' velocities v_h = Φ_h q̇ and the measurement points'
accelerations a_p = Φ_p q̈.

With the hole forces F_h and the constant part F_e held over a step, the state
z = (q, q̇, F_h, F_e, s, c), s = A sin ωt and c = A cos ωt, obeys ż = G z
with G constant (s' = ω c, c' = -ω s), so z(t + h) = exp(G h) z(t) exactly:
the step size costs no accuracy, and the sine is integrated in closed form.
exp(G h) is computed once per step size, by scaling and squaring with the
[13/13] Padé approximant (Higham 2005), in double precision, in the balanced
coordinates (ω_k q_k, q̇_k): the static-correction vectors' ω_k reach 10⁶
rad/s, and in (q, q̇) the generator's entries span 12 decades, which costs
the squarings 7 digits (measured: exp(4Gh) against exp(Gh)⁴ differs by
1e-4 of its largest entry in (q, q̇), by 2e-16 balanced).
"""

from __future__ import annotations

import math
from operator import mul

__all__ = ["ModalModel", "expm", "solve", "matmul"]


def matmul(A, B):
    """A B for lists of rows."""
    Bt = list(zip(*B))
    return [[sum(a * b for a, b in zip(row, col)) for col in Bt] for row in A]


def _add(A, B, a=1.0, b=1.0):
    return [[a * x + b * y for x, y in zip(ra, rb)] for ra, rb in zip(A, B)]


def _identity(n):
    return [[1.0 if i == j else 0.0 for j in range(n)] for i in range(n)]


def solve(A, B):
    """X with A X = B (Gaussian elimination with partial pivoting; B a list of rows)."""
    n = len(A)
    M = [list(ra) + list(rb) for ra, rb in zip(A, B)]
    for k in range(n):
        p = max(range(k, n), key=lambda i: abs(M[i][k]))
        if M[p][k] == 0.0:
            raise ZeroDivisionError("singular matrix")
        M[k], M[p] = M[p], M[k]
        pivot = M[k]
        for i in range(k + 1, n):
            f = M[i][k] / pivot[k]
            if f != 0.0:
                row = M[i]
                for j in range(k, len(row)):
                    row[j] -= f * pivot[j]
    m = len(M[0]) - n
    X = [[0.0] * m for _ in range(n)]
    for i in range(n - 1, -1, -1):
        row = M[i]
        for j in range(m):
            s = row[n + j] - sum(row[k] * X[k][j] for k in range(i + 1, n))
            X[i][j] = s / row[i]
    return X


_PADE13 = (64764752532480000.0, 32382376266240000.0, 7771770303897600.0,
           1187353796428800.0, 129060195264000.0, 10559470521600.0, 670442572800.0,
           33522128640.0, 1323241920.0, 40840800.0, 960960.0, 16380.0, 182.0, 1.0)
_THETA13 = 5.371920351148152


def expm(A):
    """exp(A) for a square list of rows: scaling and squaring, [13/13] Padé."""
    n = len(A)
    norm = max(max(sum(abs(x) for x in row) for row in A),      # the ∞- and 1-norms
               max(sum(abs(x) for x in col) for col in zip(*A)))
    s = max(0, math.ceil(math.log2(norm / _THETA13))) if norm > _THETA13 else 0
    A = [[x / 2 ** s for x in row] for row in A]
    b, I = _PADE13, _identity(n)
    A2 = matmul(A, A)
    A4 = matmul(A2, A2)
    A6 = matmul(A4, A2)
    inner = _add(_add(A6, A4, b[13], b[11]), A2, 1.0, b[9])
    U = _add(matmul(A6, inner), _add(_add(A6, A4, b[7], b[5]), _add(A2, I, b[3], b[1])))
    U = matmul(A, U)
    inner = _add(_add(A6, A4, b[12], b[10]), A2, 1.0, b[8])
    V = _add(matmul(A6, inner), _add(_add(A6, A4, b[6], b[4]), _add(A2, I, b[2], b[0])))
    R = solve(_add(V, U, 1.0, -1.0), _add(V, U))
    for _ in range(s):
        R = matmul(R, R)
    return R


class ModalModel:
    """The structure of the module docstring, for given rigid masses.

    Parameters
    ----------
    omega2 : sequence of float (r,)
        ω_k² of the basis [rad²/s²].
    damping : list of rows (r, r)
        Z = Tᵀ C0 T [1/s].
    holes : list of rows (holes, r)
        Φ_h, the holes' attachment vectors in the basis [1/√kg].
    points : list of rows (points, r)
        Φ_p, the measurement points' [1/√kg].
    excitation : sequence of float (r,)
        φ_e, the excitation point's [1/√kg].
    masses : sequence of float (holes,)
        The rigid masses at the holes [kg].

    The state is kept balanced, x = (ω_k q_k, q̇_k), and every output is one
    row of numbers times (x, F_h, F_e): a step costs one product of the
    transition's 2r rows with the (2r + holes + 3)-vector, done by
    ``sum(map(mul, row, x))`` (the fastest product pure Python has).
    """

    def __init__(self, omega2, damping, holes, points, excitation, masses):
        self.r, self.nh = len(omega2), len(holes)
        r = self.r
        Mp = [[(1.0 if i == j else 0.0) + sum(m * h[i] * h[j] for m, h in zip(masses, holes))
               for j in range(r)] for i in range(r)]
        self.masses = [float(m) for m in masses]
        # M'^-1 [Λ, Z, Φ_hᵀ, φ_e]: one solve
        rhs = [[(omega2[i] if i == j else 0.0) for j in range(r)] + list(damping[i])
               + [h[i] for h in holes] + [excitation[i]] for i in range(r)]
        X = solve(Mp, rhs)
        self.stiff = [row[:r] for row in X]
        self.damp = [row[r:2 * r] for row in X]
        self.inputs = [row[2 * r:] for row in X]     # (r, holes + 1)
        self.omega2 = list(omega2)
        self.holes, self.points = [list(h) for h in holes], [list(p) for p in points]
        #: the balancing: x = D z, D = (ω_k for q, 1 for the rest)
        self.scale = [math.sqrt(w2) if w2 > 0.0 else 1.0 for w2 in omega2]
        self.x = [0.0] * (2 * r)
        # q̈ = inputs (F_h, F_e) - stiff q - damp q̇, as rows over (x, F_h, F_e)
        qdd = [[-self.stiff[i][j] / self.scale[j] for j in range(r)]
               + [-v for v in self.damp[i]] + list(self.inputs[i]) for i in range(r)]
        #: a_p = Φ_p q̈ as rows over (x, F_h, F_e total) [m/s²]
        self.acceleration_rows = [[sum(p[k] * qdd[k][j] for k in range(r))
                                   for j in range(len(qdd[0]))] for p in self.points]
        self._steps = {}
        #: transitions computed at export for these masses: (h, ω) -> 2r rows
        self.shipped = {}

    def set_modal_velocity(self, k: int, value: float) -> None:
        """q̇_k = ``value`` (0-based k), the rest of the state unchanged.

        Parameters
        ----------
        k : int
            The mode (0-based).
        value : float
            q̇_k, of the mass-normalised modes [√kg·m/s].
        """
        self.x[self.r + k] = float(value)

    def generator(self, omega: float):
        """G of the module docstring (state q, q̇, F_h, F_e, s, c).

        Parameters
        ----------
        omega : float
            The excitation's ω [rad/s].
        """
        r, nh = self.r, self.nh
        n = 2 * r + nh + 3
        G = [[0.0] * n for _ in range(n)]
        for i in range(r):
            G[i][r + i] = 1.0
            row = G[r + i]
            for j in range(r):
                row[j] = -self.stiff[i][j]
                row[r + j] = -self.damp[i][j]
            for j in range(nh + 1):
                row[2 * r + j] = self.inputs[i][j]
            row[2 * r + nh + 1] = self.inputs[i][nh]          # the sine acts where F_e does
        s, c = 2 * r + nh + 1, 2 * r + nh + 2
        G[s][c], G[c][s] = omega, -omega
        return G

    def balanced_generator(self, omega: float):
        """D G D⁻¹, D = (ω_k for q, 1 for the rest): G in the balanced coordinates.

        Parameters
        ----------
        omega : float
            The excitation's ω [rad/s].
        """
        G = self.generator(omega)
        D = self.scale + [1.0] * (len(G) - self.r)
        return [[G[i][j] * D[i] / D[j] for j in range(len(G))] for i in range(len(G))]

    def ship(self, transitions, masses) -> None:
        """Use the transitions an export computed (``structure.json``'s list of
        {"h", "omega", "masses", "rows"}) whose masses are ``masses``: the
        pure-Python exponential then runs only for other steps, frequencies or
        masses (it takes a minute for a state of 400)."""
        for t in transitions:
            if list(t["masses"]) == list(masses) and len(t["rows"]) == 2 * self.r:
                self.shipped[(float(f"{t['h']:.12g}"), float(t["omega"]))] = t["rows"]

    def transition(self, h: float, omega: float):
        """The first 2r rows of exp(D G D⁻¹ h), the step in the balanced
        coordinates, as tuples; cached per (h, ω), h to 12 significant digits.

        A master that keeps time in integers (libcosim: nanoseconds) passes
        step sizes a few ulps apart (1e-4, 9.999999999999996e-05, ...); each
        would cost a new exponential (seconds in pure Python). Rounding h to
        12 digits changes it by at most 5e-13 of itself, a phase error of
        5e-13 ω h per step: round-off beside the step's own.

        Parameters
        ----------
        h : float
            The step [s].
        omega : float
            The excitation's ω [rad/s].
        """
        h = float(f"{h:.12g}")
        key = (h, omega)
        if key not in self._steps and key in self.shipped:
            self._steps[key] = [tuple(row) for row in self.shipped[key]]
        if key not in self._steps:
            E = expm([[g * h for g in row] for row in self.balanced_generator(omega)])
            self._steps[key] = [tuple(row) for row in E[:2 * self.r]]
        return self._steps[key]

    def step(self, t: float, h: float, forces, excitation: float, amplitude: float,
             frequency: float) -> None:
        """Advance from t to t + h with the hole forces ``forces`` [N] and the
        excitation force ``excitation`` [N] held, plus A sin(2πf t) [N].

        Parameters
        ----------
        t, h : float
            The step's start and length [s].
        amplitude : float
            A [N].
        frequency : float
            f [Hz].
        """
        w = 2.0 * math.pi * frequency
        x = self.x + list(forces) + [excitation, amplitude * math.sin(w * t),
                                     amplitude * math.cos(w * t)]
        self.x = [sum(map(mul, row, x)) for row in self.transition(h, w)]

    def hole_velocities(self) -> list:
        """Φ_h q̇ [m/s]."""
        qd = self.x[self.r:]
        return [sum(map(mul, row, qd)) for row in self.holes]

    def point_accelerations(self, forces, excitation_total: float) -> list:
        """Φ_p q̈ [m/s²] for the present state and forces.

        Parameters
        ----------
        excitation_total : float
            The excitation force at this instant [N].
        """
        x = self.x + list(forces) + [excitation_total]
        return [sum(map(mul, row, x)) for row in self.acceleration_rows]

    def energy(self) -> float:
        """The stored energy ½ q̇ᵀ M' q̇ + ½ qᵀ Λ q [J], M' = I + Φ_hᵀ diag(m) Φ_h."""
        r, qd = self.r, self.x[self.r:]
        kinetic = sum(v * v for v in qd) + sum(
            m * v * v for m, v in zip(self.masses, self.hole_velocities()))
        strain = sum(v * v for v, w2 in zip(self.x[:r], self.omega2) if w2 > 0.0)
        return 0.5 * (kinetic + strain)
