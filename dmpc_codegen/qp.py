"""Parametric sparse QPs in OSQP form, assembled from CasADi stage functions.

    minimize ½ zᵀ P z + q(θ)ᵀ z   subject to   l(θ) ≤ A z ≤ u(θ)

The decision vector is stage-major, z = [w_0, w_1, …, w_N] with w_k = [x_k; u_k; s_k]
(state, input, slacks). The paper's constraints range over k = 0…N for inputs too, so every
stage has the same layout; u_N only carries its input cost and bounds. Rows are

    [x_0 = x0 (n_x) | dynamics x_{k+1} = A x_k + B u_k (+ c_k), k < N | stage rows, k ≤ N].

The first two blocks are equalities at every θ (``ParametricQP.equality_rows``: a backend
whose library separates equalities, like PIQP, reads them from there), the stage rows are
inequalities (l ≤ A z ≤ u, either bound possibly ±INFINITY).

P and A have fixed sparsity; θ enters q, l, u (and P's values for the vertical problem)
through a CasADi MX function that maps one SX stage function over the horizon, so building,
nnz and evaluation grow linearly in N and the same function can be generated as C.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from collections.abc import Callable

import casadi as ca
import numpy as np
import scipy.sparse as sp

from .errors import ProblemError, ThetaError

INFINITY = 1e30
"""OSQP's infinity: bounds at ±INFINITY are absent."""


@dataclass(frozen=True)
class ThetaField:
    """One named block of θ: ``size`` numbers at ``offset``, read row-major as ``shape``."""

    name: str
    offset: int
    shape: tuple[int, ...]

    @property
    def size(self) -> int:
        return math.prod(self.shape)  # np.prod costs ~10 µs; every θ packing asks


class ThetaLayout:
    """The ordered named fields of the parameter vector θ."""

    def __init__(self, shapes: list[tuple[str, tuple[int, ...]]]):
        self.fields: list[ThetaField] = []
        offset = 0
        for name, shape in shapes:
            self.fields.append(ThetaField(name, offset, tuple(shape)))
            offset += self.fields[-1].size
        self.size = offset
        self._by_name = {f.name: f for f in self.fields}

    def __getitem__(self, name: str) -> ThetaField:
        return self._by_name[name]

    @property
    def names(self) -> list[str]:
        return [f.name for f in self.fields]

    def pack(self, **arrays) -> np.ndarray:
        """θ from one array per field; every field is required and checked for shape.

        Called for every solve: the common case (the right fields, shapes and finite
        numbers) costs one pass; anything else goes through :meth:`_pack_checked`, whose
        error names the first offending field."""
        if arrays.keys() == self._by_name.keys():
            theta = np.empty(self.size)
            try:
                for f in self.fields:
                    array = np.asarray(arrays[f.name], dtype=float)
                    if array.shape != f.shape:
                        break
                    theta[f.offset:f.offset + f.size] = array.ravel()
                else:
                    if np.isfinite(theta).all():
                        return theta
            except (TypeError, ValueError):
                pass
        return self._pack_checked(arrays)

    def _pack_checked(self, arrays: dict) -> np.ndarray:
        missing = [n for n in self.names if n not in arrays]
        extra = [n for n in arrays if n not in self._by_name]
        if missing or extra:
            raise ThetaError(f"theta fields: missing {missing}, unknown {extra}; "
                             f"expected {self.names}")
        theta = np.empty(self.size)
        for f in self.fields:
            theta[f.offset:f.offset + f.size] = _field_values(f, arrays[f.name]).ravel()
        return theta

    def unpack(self, theta: np.ndarray) -> dict[str, np.ndarray]:
        """The named fields of θ as arrays (views)."""
        theta = check_theta(theta, self.size)
        return {f.name: theta[f.offset:f.offset + f.size].reshape(f.shape) for f in self.fields}

    def describe(self) -> list[dict]:
        """JSON-friendly description (names, offsets, shapes)."""
        return [{"name": f.name, "offset": f.offset, "shape": list(f.shape)} for f in self.fields]


def _field_values(f: ThetaField, value) -> np.ndarray:
    """One θ field as a float array of its shape with finite entries, or ThetaError."""
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ThetaError(f"theta.{f.name}: expected numbers of shape {f.shape}, got "
                         f"{type(value).__name__} {value!r:.60}") from None
    if array.shape != f.shape:
        raise ThetaError(f"theta.{f.name}: expected shape {f.shape}, got {array.shape}")
    bad = ~np.isfinite(array.ravel())
    if bad.any():
        raise ThetaError(f"theta.{f.name}: entries must be finite, got {array.ravel()[bad][0]} "
                         f"at index {int(np.flatnonzero(bad)[0])}")
    return array


def check_theta(theta, size: int) -> np.ndarray:
    """θ as a contiguous float vector of the right size, with finite entries."""
    try:
        theta = np.ascontiguousarray(theta, dtype=float).ravel()
    except (TypeError, ValueError):
        raise ThetaError(f"theta: expected {size} numbers, got {type(theta).__name__}") from None
    if theta.size != size:
        raise ThetaError(f"theta: expected {size} entries, got {theta.size}")
    if not np.isfinite(theta).all():
        raise ThetaError("theta: entries must be finite")
    return theta


@dataclass
class StageSpec:
    """What a problem defines; :func:`build_parametric_qp` turns it into a ParametricQP."""

    name: str
    A: np.ndarray
    """Discrete dynamics x_{k+1} = A x_k + B u_k of the stacked state."""
    B: np.ndarray
    n_slack: int
    n_stage_param: int
    """Size of the per-stage parameter p_k (column k of the stage parameter matrix)."""
    cost: Callable[[ca.SX, ca.SX], ca.SX]
    """l(w_k, p_k): quadratic in w_k."""
    constraints: Callable[[ca.SX, ca.SX], tuple[list, list, list]]
    """(rows, lower, upper): rows linear and homogeneous in w_k, bounds depend on p_k only."""
    theta_shapes: Callable[[int], list[tuple[str, tuple[int, ...]]]]
    """N ↦ the θ layout."""
    assemble: Callable[[dict[str, ca.MX], int], tuple[ca.MX, ca.MX]]
    """(θ fields as MX, N) ↦ (x0, stage parameter matrix n_p × (N+1))."""
    nominal: Callable[[int], dict[str, np.ndarray]]
    """N ↦ a representative θ (used for setup; all P entries nonzero)."""
    blocks: dict[str, tuple[int, int]] = field(default_factory=dict)
    """Named slices (start, stop) of w_k, e.g. {'x': (0, 4), 'u': (4, 6)}; names starting
    with 'u' are inputs and are unpacked for k < N only."""
    drift: Callable[[dict[str, ca.MX], int], ca.MX] | None = None
    """(θ fields as MX, N) ↦ c (n_x × N): the dynamics become x_{k+1} = A x_k + B u_k + c_k
    (an estimated disturbance, a predicted deck motion); None: c = 0, the paper's models."""

    @property
    def nx(self) -> int:
        return self.A.shape[0]

    @property
    def nu(self) -> int:
        return self.B.shape[1]

    @property
    def nw(self) -> int:
        return self.nx + self.nu + self.n_slack


@dataclass
class QPData:
    """Values of the θ-dependent QP data. Arrays are reused by the next evaluation."""

    q: np.ndarray
    l: np.ndarray
    u: np.ndarray
    Px: np.ndarray | None
    """New values of ``P.data`` (CSC order), or None when P does not depend on θ."""


class ParametricQP:
    """A QP family over θ with fixed sparsity (see the module docstring)."""

    def __init__(self, spec: StageSpec, horizon: int, P: sp.csc_matrix, A: sp.csc_matrix,
                 layout: ThetaLayout, data_function: ca.Function, p_depends_on_theta: bool):
        self.spec = spec
        self.name = spec.name
        self.horizon = horizon
        self.P = P
        self.A = A
        self.theta_layout = layout
        self.data_function = data_function
        self.p_depends_on_theta = p_depends_on_theta
        self._p_diagonal: np.ndarray | None = None
        self._buffers = [np.zeros(data_function.nnz_out(i)) for i in range(data_function.n_out())]
        self._theta = np.zeros(layout.size)
        # Evaluated through its SX expansion: the same operations without the MX virtual
        # machine's per-node dispatch (4–6× faster at N = 100; ~1 ms to expand). The MX
        # function stays what is generated as C (its node count does not grow with N).
        self._buffer, self._eval = data_function.expand().buffer()
        self._buffer.set_arg(0, memoryview(self._theta))
        for i, out in enumerate(self._buffers):
            self._buffer.set_res(i, memoryview(out))

    @property
    def n(self) -> int:
        """Number of decision variables."""
        return self.P.shape[0]

    @property
    def m(self) -> int:
        """Number of constraint rows."""
        return self.A.shape[0]

    @property
    def nnz(self) -> int:
        return self.P.nnz + self.A.nnz

    @property
    def n_equality(self) -> int:
        """Rows that are equalities at every θ: x₀ = x0 and the dynamics, (N+1)·n_x."""
        return (self.horizon + 1) * self.spec.nx

    @property
    def equality_rows(self) -> slice:
        """The equality rows (l = u at every θ) ahead of the stage rows (inequalities)."""
        return slice(0, self.n_equality)

    @property
    def p_diagonal(self) -> np.ndarray:
        """Positions of P's diagonal in ``P.data`` (its values must be ≥ 0: P ⪰ 0)."""
        if self._p_diagonal is None:
            columns = np.repeat(np.arange(self.n), np.diff(self.P.indptr))
            self._p_diagonal = np.flatnonzero(self.P.indices == columns)
        return self._p_diagonal

    def evaluate(self, theta) -> QPData:
        """q, l, u (and P values) at θ, without converting through CasADi DM."""
        self._theta[:] = check_theta(theta, self.theta_layout.size)
        self._eval()
        q, l, u = self._buffers[:3]
        return QPData(q, l, u, self._buffers[3] if self.p_depends_on_theta else None)

    def pack_theta(self, **arrays) -> np.ndarray:
        return self.theta_layout.pack(**arrays)

    def nominal_theta(self) -> np.ndarray:
        return self.theta_layout.pack(**self.spec.nominal(self.horizon))

    def unpack(self, z: np.ndarray) -> dict[str, np.ndarray]:
        """Split a solution into trajectories: states (N+1 rows), inputs (N rows), slacks."""
        z = np.asarray(z)
        if z.ndim != 1 or z.size != self.n:
            raise ThetaError(f"{self.name}: a solution z has {self.n} entries, got shape {z.shape}")
        stages = z.reshape(self.horizon + 1, self.spec.nw)
        return {name: stages[:self.horizon if name.startswith("u") else None, a:b]
                for name, (a, b) in self.spec.blocks.items()}

    def dimensions(self) -> dict[str, int]:
        return {"n": self.n, "m": self.m, "nnz_P": int(self.P.nnz), "nnz_A": int(self.A.nnz),
                "n_theta": self.theta_layout.size}


def _stage_function(spec: StageSpec) -> tuple[ca.Function, sp.csc_matrix, np.ndarray, bool]:
    """The SX stage map p_k ↦ (q_k, l_k, u_k, nz(triu ∇²l)) plus the constant row Jacobian."""
    w, p = ca.SX.sym("w", spec.nw), ca.SX.sym("p", spec.n_stage_param)
    cost = spec.cost(w, p)
    hessian = ca.triu(ca.hessian(cost, w)[0])
    if ca.depends_on(hessian, w):
        raise ProblemError(f"{spec.name}: stage cost is not quadratic")
    gradient = ca.substitute(ca.gradient(cost, w), w, ca.DM.zeros(spec.nw))
    rows, lower, upper = spec.constraints(w, p)
    rows = ca.vertcat(*rows)
    jacobian = ca.jacobian(rows, w)
    if ca.depends_on(jacobian, ca.vertcat(w, p)) or ca.depends_on(
            ca.substitute(rows, w, ca.DM.zeros(spec.nw)), p):
        raise ProblemError(f"{spec.name}: stage rows must be linear in w and free of p")
    nz = ca.vertcat(*[hessian.nz[i] for i in range(hessian.nnz())]) if hessian.nnz() else ca.SX()
    stage = ca.Function(f"{spec.name}_stage", [p],
                        [gradient, ca.vertcat(*lower), ca.vertcat(*upper), nz],
                        ["p"], ["q", "l", "u", "Px"])
    hess_pattern = _csc_pattern(hessian.sparsity())
    row_jacobian = sp.csc_matrix(np.array(ca.Function("row_jacobian", [], [jacobian])()["o0"]))
    return stage, hess_pattern, row_jacobian, ca.depends_on(hessian, p)


def _csc_pattern(sparsity: ca.Sparsity) -> sp.csc_matrix:
    n_rows, n_cols = sparsity.size()
    colind, row = np.array(sparsity.colind()), np.array(sparsity.row(), dtype=np.int64)
    return sp.csc_matrix((np.ones(row.size), row, colind), shape=(n_rows, n_cols))


def _block_diagonal(pattern: sp.csc_matrix, count: int, data: np.ndarray) -> sp.csc_matrix:
    """``count`` copies of one CSC pattern on the diagonal, keeping explicit zeros in data."""
    size, nnz = pattern.shape[0], pattern.nnz
    blocks = np.arange(count)
    indices = (pattern.indices[None, :] + size * blocks[:, None]).ravel()
    counts = np.tile(np.diff(pattern.indptr), count)
    indptr = np.concatenate([[0], np.cumsum(counts)])
    assert data.size == nnz * count
    return sp.csc_matrix((data, indices, indptr), shape=(size * count, size * count))


def _constraint_matrix(spec: StageSpec, row_jacobian: sp.csc_matrix, N: int) -> sp.csc_matrix:
    nx, nw = spec.nx, spec.nw
    select_x = sp.hstack([sp.eye(nx), sp.csc_matrix((nx, nw - nx))])
    step = sp.hstack([sp.csc_matrix(spec.A), sp.csc_matrix(spec.B),
                      sp.csc_matrix((nx, spec.n_slack))])
    initial = sp.hstack([select_x, sp.csc_matrix((nx, N * nw))])
    dynamics = (sp.kron(sp.eye(N, N + 1, k=1), select_x) - sp.kron(sp.eye(N, N + 1), step))
    stage_rows = sp.kron(sp.eye(N + 1), row_jacobian)
    A = sp.vstack([initial, dynamics, stage_rows]).tocsc()
    A.eliminate_zeros()
    A.sort_indices()
    return A


def _data_function(spec: StageSpec, stage: ca.Function, layout: ThetaLayout, N: int,
                   p_depends: bool) -> ca.Function:
    theta = ca.MX.sym("theta", layout.size)
    fields = {}
    for f in layout.fields:
        block = theta[f.offset:f.offset + f.size]
        # Row-major (rows, cols) in θ is column-major (cols, rows): column k = row k.
        fields[f.name] = ca.reshape(block, f.shape[1], f.shape[0]) if len(f.shape) == 2 else block
    x0, stage_params = spec.assemble(fields, N)
    q_k, l_k, u_k, px_k = stage.map(N + 1, "serial")(stage_params)
    drift = ca.MX.zeros(N * spec.nx) if spec.drift is None else ca.vec(spec.drift(fields, N))
    outputs = [ca.vec(q_k), ca.vertcat(x0, drift, ca.vec(l_k)), ca.vertcat(x0, drift, ca.vec(u_k))]
    names = ["q", "l", "u"]
    if p_depends:
        outputs.append(ca.vec(px_k))
        names.append("Px")
    return ca.Function(f"{spec.name}_data", [theta], outputs, ["theta"], names)


def build_parametric_qp(spec: StageSpec, horizon: int) -> ParametricQP:
    """Assemble the horizon-N QP of ``spec`` (O(N) work and memory)."""
    if not isinstance(horizon, (int, np.integer)) or horizon < 2:
        raise ProblemError(f"horizon: must be an integer of at least 2, got {horizon!r}")
    N = int(horizon)
    stage, hess_pattern, row_jacobian, p_depends = _stage_function(spec)
    layout = ThetaLayout(spec.theta_shapes(N))
    data_function = _data_function(spec, stage, layout, N, p_depends)
    A = _constraint_matrix(spec, row_jacobian, N)
    P = _block_diagonal(hess_pattern, N + 1, np.zeros(hess_pattern.nnz * (N + 1)))
    qp = ParametricQP(spec, N, P, A, layout, data_function, p_depends)
    if p_depends:
        P.data[:] = qp.evaluate(qp.nominal_theta()).Px
    else:
        stage_px = np.array(stage(np.zeros(spec.n_stage_param))[3]).ravel()
        P.data[:] = np.tile(stage_px, N + 1)
    return qp
