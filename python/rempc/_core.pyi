"""Type stubs of the private native module ``rempc._core`` (checked by mypy.stubtest)."""

__version__: str
__all__ = ["__version__"]

# pyo3 fills __all__ with every registered name; each section owner adds theirs here.
__all__ = [
    "__version__",
    # sets, tightening, feedback
    "Polytope",
    "Zonotope",
    "NilpotentFeedback",
    "Tightening",
    "tighten",
    "deadbeat_feedback",
    "optimal_feedback",
]

# ---------------------------------------------------------------- sets, tightening, feedback
# Array arguments accept anything numpy converts to a real array.

from collections.abc import Iterator, Sequence
from types import NotImplementedType
from typing import Any, Literal, TypeAlias, final

import numpy as np
from numpy.typing import ArrayLike, NDArray

_F: TypeAlias = NDArray[np.float64]
_Backend: TypeAlias = Literal["auto", "qhull", "cdd"]

@final
class Polytope:
    __array_ufunc__: None
    def __new__(cls, H: ArrayLike, h: ArrayLike) -> Polytope: ...
    @staticmethod
    def box(lo: ArrayLike, hi: ArrayLike) -> Polytope: ...
    @staticmethod
    def from_vertices(V: ArrayLike, backend: _Backend = "auto") -> Polytope: ...
    @property
    def H(self) -> _F: ...
    @property
    def h(self) -> _F: ...
    @property
    def dim(self) -> int: ...
    @property
    def n_facets(self) -> int: ...
    def support(self, directions: ArrayLike, return_maximizer: bool = False) -> Any: ...
    def support_with_maximizer(self, direction: ArrayLike) -> tuple[float, _F | None]: ...
    def pontryagin_difference(self, Q: Polytope | Zonotope) -> Polytope: ...
    def __sub__(self, value: Polytope | Zonotope, /) -> Polytope: ...
    def __rsub__(self, value: object, /) -> NotImplementedType: ...
    def intersect(self, other: Polytope) -> Polytope: ...
    def __and__(self, value: Polytope, /) -> Polytope: ...
    def __rand__(self, value: object, /) -> NotImplementedType: ...
    def preimage(self, M: ArrayLike, t: ArrayLike | None = None) -> Polytope: ...
    # image and __rmatmul__ replaced by rempc.sets (the vertex route past Fourier–Motzkin's
    # row bound)
    def image(self, M: ArrayLike) -> Polytope: ...
    def __rmatmul__(self, value: ArrayLike, /) -> Polytope: ...
    def __matmul__(self, value: object, /) -> NotImplementedType: ...
    def translate(self, t: ArrayLike) -> Polytope: ...
    # replaced by rempc.sets (the vertex route: "vertex", and "auto" past Fourier–Motzkin's
    # row bound)
    def project(
        self,
        dims: Sequence[int],
        method: Literal["auto", "fourier-motzkin", "support-walk", "vertex"] | None = None,
    ) -> Polytope: ...
    # replaced by rempc.sets (the vertex route past Fourier–Motzkin's row bound; Z + P)
    def minkowski_sum(self, Q: Polytope | Zonotope) -> Polytope: ...
    def __add__(self, value: object, /) -> Polytope | NotImplementedType: ...
    def __radd__(self, value: object, /) -> Polytope | NotImplementedType: ...
    @staticmethod
    def convex_hull(parts: Any) -> Polytope: ...
    def minimal(self) -> Polytope: ...
    def minimal_indices(self) -> list[int]: ...
    def chebyshev_center(self) -> tuple[_F, float]: ...
    def is_empty(self) -> bool: ...
    def emptiness_certificate(self) -> _F | None: ...
    def is_bounded(self) -> bool: ...
    def contains(self, points: ArrayLike, tol: float | None = None) -> Any: ...
    def contains_set(self, other: Polytope | Zonotope) -> bool: ...
    def bounding_box(self) -> tuple[_F, _F]: ...
    # vertices, from_vertices and plot are Python (qhull, pycddlib, matplotlib): rempc.sets
    # adds them to this class when rempc is imported
    def vertices(self, backend: _Backend = "auto") -> _F: ...
    def plot(self, ax: Any = None, dims: tuple[int, ...] = ..., **kwargs: Any) -> Any: ...
    def __reduce__(self) -> tuple[Any, tuple[_F, _F]]: ...

@final
class Zonotope:
    __array_ufunc__: None
    def __new__(cls, center: ArrayLike, generators: ArrayLike) -> Zonotope: ...
    @staticmethod
    def box(lo: ArrayLike, hi: ArrayLike) -> Zonotope: ...
    @property
    def center(self) -> _F: ...
    @property
    def generators(self) -> _F: ...
    @property
    def dim(self) -> int: ...
    @property
    def n_generators(self) -> int: ...
    def map(self, M: ArrayLike) -> Zonotope: ...
    def __rmatmul__(self, value: ArrayLike, /) -> Zonotope: ...
    def __matmul__(self, value: object, /) -> NotImplementedType: ...
    def minkowski_sum(self, other: Zonotope) -> Zonotope: ...
    def __add__(self, value: Zonotope, /) -> Zonotope: ...
    def __radd__(self, value: object, /) -> NotImplementedType: ...
    def support(self, directions: ArrayLike) -> Any: ...
    def to_polytope(self) -> Polytope: ...
    def bounding_box(self) -> tuple[_F, _F]: ...
    # added by rempc.sets (matplotlib), as Polytope.plot
    def plot(self, ax: Any = None, dims: tuple[int, ...] = ..., **kwargs: Any) -> Any: ...
    def __reduce__(self) -> tuple[Any, tuple[_F, _F]]: ...

@final
class NilpotentFeedback:
    def __new__(
        cls, A: ArrayLike, B: ArrayLike, L: ArrayLike, M: ArrayLike
    ) -> NilpotentFeedback: ...
    @property
    def L(self) -> _F: ...
    @property
    def M(self) -> _F: ...
    @property
    def N_np(self) -> int: ...
    def __reduce__(self) -> tuple[Any, tuple[_F, _F, _F, _F]]: ...

@final
class Tightening:
    def __new__(cls, Y: Polytope, offsets: ArrayLike, steady: ArrayLike) -> Tightening: ...
    def __reduce__(self) -> tuple[Any, tuple[Polytope, _F, _F]]: ...
    @property
    def offsets(self) -> _F: ...
    @property
    def steady(self) -> _F: ...
    @property
    def N(self) -> int: ...
    @property
    def Y(self) -> Polytope: ...
    def stage(self, j: int) -> Polytope: ...
    def steady_set(self) -> Polytope: ...

def tighten(
    Y: Polytope,
    W: Polytope | Zonotope,
    C: ArrayLike,
    D: ArrayLike,
    feedback: NilpotentFeedback,
    N: int,
    eps: float | None = None,
) -> Tightening: ...
def deadbeat_feedback(A: ArrayLike, B: ArrayLike) -> NilpotentFeedback: ...
def optimal_feedback(
    A: ArrayLike,
    B: ArrayLike,
    C: ArrayLike,
    D: ArrayLike,
    Y: Polytope,
    W: Polytope | Zonotope,
    N_np: int,
    weights: ArrayLike | None = None,
) -> NilpotentFeedback: ...

# ---------------------------------------------------------------- invariant sets
# rempc.invariant wraps these in documented result types.

__all__ += [
    "max_positively_invariant",
    "mrpi_outer",
    "backward_reachable",
    "max_control_invariant",
    "certify_backward_reachable",
]

_OnMaxIter: TypeAlias = Literal["raise", "return"]
# (validity, tightness, excess, facets, directions); rempc.certify.SetCertificate wraps it
_Cert: TypeAlias = tuple[float, float, float, int, int]

def max_positively_invariant(
    A: ArrayLike,
    X: Polytope,
    W: Polytope | Zonotope | None,
    max_iter: int,
    on_max_iter: _OnMaxIter,
) -> tuple[Polytope, str, int, float]: ...
def mrpi_outer(
    A: ArrayLike, W: Polytope | Zonotope, epsilon: float | None, max_s: int, polytope: bool
) -> tuple[int, float, float, float, Zonotope | None, Polytope | None, float | None]: ...
def backward_reachable(
    A: ArrayLike,
    B: ArrayLike,
    X: Polytope,
    U: Polytope,
    W: Polytope | Zonotope | None,
    target: Polytope,
    steps: int,
) -> list[Polytope]: ...
def max_control_invariant(
    A: ArrayLike,
    B: ArrayLike,
    X: Polytope,
    U: Polytope,
    W: Polytope | Zonotope | None,
    max_iter: int,
    on_max_iter: _OnMaxIter,
) -> tuple[Polytope, str, int, float]: ...
def certify_backward_reachable(
    A: ArrayLike,
    B: ArrayLike,
    X: Polytope,
    U: Polytope,
    W: Polytope | Zonotope | None,
    target: Polytope,
    sets: Sequence[Polytope],
) -> list[_Cert]: ...

# ---------------------------------------------------------------- certificates of set operations
# rempc.certify wraps these in SetCertificate.

__all__ += ["certify_projection", "certify_image", "certify_minkowski_sum", "certify_convex_hull"]

def certify_projection(P: Polytope, dims: Sequence[int], R: Polytope) -> _Cert: ...
def certify_image(P: Polytope, M: ArrayLike, R: Polytope) -> _Cert: ...
def certify_minkowski_sum(P: Polytope, Q: Polytope | Zonotope, R: Polytope) -> _Cert: ...
def certify_convex_hull(parts: Any, R: Polytope) -> _Cert: ...

# ---------------------------------------------------------------- cost and MPC solver

__all__ += ["QuadraticResidual", "ResidualCost"]

@final
class QuadraticResidual:
    """r(z, p) = zᵀQz + qᵀz + c − p[param], weighted by ``weight`` in a ResidualCost.

    ``rempc.QuadraticResidual`` is this class."""

    def __new__(
        cls, Q: ArrayLike, q: ArrayLike, c: float, param: int | None = None, weight: float = 1.0
    ) -> QuadraticResidual: ...
    @staticmethod
    def product(
        a1: ArrayLike,
        b1: float,
        a2: ArrayLike,
        b2: float,
        param: int | None = None,
        weight: float = 1.0,
    ) -> QuadraticResidual: ...
    @staticmethod
    def affine(
        a: ArrayLike, b: float, param: int | None = None, weight: float = 1.0
    ) -> QuadraticResidual: ...
    def compose_affine(self, S: ArrayLike, s0: ArrayLike) -> QuadraticResidual: ...
    def value(self, z: ArrayLike, p: ArrayLike | None = None) -> float: ...
    def gradient(self, z: ArrayLike) -> NDArray[np.float64]: ...
    def native(self) -> QuadraticResidual: ...
    @property
    def Q(self) -> NDArray[np.float64]: ...
    @property
    def q(self) -> NDArray[np.float64]: ...
    @property
    def c(self) -> float: ...
    @property
    def param(self) -> int | None: ...
    @property
    def weight(self) -> float: ...
    @property
    def dim(self) -> int: ...
    def __reduce__(
        self,
    ) -> tuple[Any, tuple[_F, _F, float, int | None, float]]: ...

@final
class ResidualCost:
    """l(z, p) = Σ_i w_i r_i(z, p)². ``rempc.ResidualCost`` is this class."""

    def __new__(cls, residuals: Sequence[QuadraticResidual], n_params: int) -> ResidualCost: ...
    def value(self, z: ArrayLike, p: ArrayLike | None = None) -> float: ...
    def residuals(self, z: ArrayLike, p: ArrayLike | None = None) -> NDArray[np.float64]: ...
    def jacobian(self, z: ArrayLike, p: ArrayLike | None = None) -> NDArray[np.float64]: ...
    def gradient(self, z: ArrayLike, p: ArrayLike | None = None) -> NDArray[np.float64]: ...
    def weights(self) -> NDArray[np.float64]: ...
    def compose_affine(self, S: ArrayLike, s0: ArrayLike) -> ResidualCost: ...
    def native(self) -> ResidualCost: ...
    def casadi(self, z: Any, p: Any) -> Any: ...
    @property
    def terms(self) -> tuple[QuadraticResidual, ...]: ...
    @property
    def dim(self) -> int: ...
    @property
    def n_params(self) -> int: ...
    def __len__(self) -> int: ...
    def __reduce__(self) -> tuple[Any, tuple[tuple[QuadraticResidual, ...], int]]: ...

__all__ += [
    "QP_METHODS",
    "check_horizon_problem",
    "MpcSolver",
    "SteadyTargetSolver",
    "MpcSolution",
    "TargetSolution",
]

_Status: TypeAlias = Literal[
    "solved", "max_iterations", "infeasible", "time_limit", "numerical_error"
]

@final
class MpcSolution:
    """The result of one ``MpcSolver.solve`` (immutable; arrays are copies).

    Also built by the CasADi backend (``rempc.backends.casadi``), from keyword arguments.
    """

    def __new__(
        cls,
        *,
        status: str,
        u: ArrayLike,
        x: ArrayLike,
        y: ArrayLike,
        cost: float,
        iterations: int,
        max_violation: float,
        qp_iterations: int = 0,
        solve_time_s: float = 0.0,
        soft_slack: float = 0.0,
        clarabel_qps: int = 0,
    ) -> MpcSolution: ...
    @property
    def status(self) -> _Status: ...
    @property
    def u(self) -> _F:
        """Planned inputs, shape (N, m)."""
    @property
    def x(self) -> _F:
        """Planned states, shape (N + 1, n); ``x[0]`` is the initial state."""
    @property
    def y(self) -> _F:
        """Planned outputs ``C x_j + D u_j``, shape (N, l)."""
    @property
    def cost(self) -> float:
        """The controller's own objective of the plan."""
    @property
    def iterations(self) -> int: ...
    @property
    def qp_iterations(self) -> int: ...
    @property
    def clarabel_qps(self) -> int:
        """QPs of the solve that clarabel solved (0: every QP was the reduced method's)."""
    @property
    def solve_time_s(self) -> float: ...
    @property
    def max_violation(self) -> float:
        """Worst violation of the hard constraints by the plan."""
    @property
    def soft_slack(self) -> float:
        """Sum of the soft problem's output slacks (0 for the hard problem)."""

@final
class TargetSolution:
    """The result of one ``SteadyTargetSolver.solve``: ``(x*_s, u*_s)``."""

    def __new__(
        cls, *, status: str, x: ArrayLike, u: ArrayLike, cost: float, iterations: int
    ) -> TargetSolution: ...
    @property
    def status(self) -> _Status: ...
    @property
    def x(self) -> _F: ...
    @property
    def u(self) -> _F: ...
    @property
    def cost(self) -> float: ...
    @property
    def iterations(self) -> int: ...

#: Every ``qp_method`` name the native SQP takes (the core's one list).
QP_METHODS: tuple[str, ...]

def check_horizon_problem(
    A: ArrayLike,
    B: ArrayLike,
    C: ArrayLike,
    D: ArrayLike,
    normals: ArrayLike,
    N: int,
    *,
    stage_cost: str,
    terminal: str,
    economic_dim: int | None = None,
    Q: ArrayLike | None = None,
    R: ArrayLike | None = None,
    QV: ArrayLike | None = None,
    RV: ArrayLike | None = None,
    soft_penalty: float = 1e4,
) -> None:
    """Check a horizon problem by ``MpcSolver``'s rules without building a solver."""

@final
class MpcSolver:
    """The horizon problem, built once; ``solve`` returns an :class:`MpcSolution`."""

    def __new__(
        cls,
        A: ArrayLike,
        B: ArrayLike,
        C: ArrayLike,
        D: ArrayLike,
        normals: ArrayLike,
        N: int,
        *,
        stage_cost: str,
        terminal: str,
        economic: ResidualCost | None = None,
        Q: ArrayLike | None = None,
        R: ArrayLike | None = None,
        QV: ArrayLike | None = None,
        RV: ArrayLike | None = None,
        soft_penalty: float = 1e4,
        tol: float = 1e-8,
        max_iter: int = 50,
        qp_tol: float = 1e-9,
        qp_max_iter: int = 100,
        time_limit_s: float | None = None,
        warm_start: bool = True,
        qp_method: str = "active_set",
    ) -> MpcSolver: ...
    def set_offsets(self, stage_offsets: ArrayLike, steady_offsets: ArrayLike) -> None: ...
    def solve(
        self,
        x0: ArrayLike,
        p: ArrayLike,
        x_target: ArrayLike,
        u_target: ArrayLike,
        soft: bool = False,
    ) -> MpcSolution: ...
    def set_affine(self, c: ArrayLike) -> None:
        """The known affine term ``c`` of ``x⁺ = A x + B u + c`` (zero until set)."""
    def reset_warm_start(self) -> None: ...
    @property
    def N(self) -> int: ...

@final
class SteadyTargetSolver:
    """min l(x, u, p) s.t. x = Ax + Bu, H(Cx + Du) ≤ steady offsets."""

    def __new__(
        cls,
        A: ArrayLike,
        B: ArrayLike,
        C: ArrayLike,
        D: ArrayLike,
        normals: ArrayLike,
        economic: ResidualCost,
        *,
        tol: float = 1e-10,
        max_iter: int = 100,
    ) -> SteadyTargetSolver: ...
    def solve(
        self, steady_offsets: ArrayLike, p: ArrayLike, z_init: ArrayLike | None = None
    ) -> TargetSolution: ...
    def set_affine(self, c: ArrayLike) -> None:
        """The known affine term ``c`` of ``x = A x + B u + c`` (zero until set)."""

__all__ += ["HorizonStep", "StepOutcome"]

@final
class StepOutcome:
    """What one ``HorizonStep.step`` did (absolute units); unpacks, in the order of its
    attributes, as the 16-tuple ``HorizonStep.step`` returned before it was typed."""

    @property
    def status(self) -> str: ...
    @property
    def fallback(self) -> str: ...
    @property
    def hard_status(self) -> str | None: ...
    @property
    def u_pred(self) -> _F: ...
    @property
    def x_pred(self) -> _F: ...
    @property
    def y_pred(self) -> _F: ...
    @property
    def cost(self) -> float: ...
    @property
    def x_target(self) -> _F: ...
    @property
    def u_target(self) -> _F: ...
    @property
    def iterations(self) -> int: ...
    @property
    def solve_time_s(self) -> float: ...
    @property
    def w(self) -> _F | None: ...
    @property
    def w_in_W(self) -> bool | None: ...
    @property
    def certificate(self) -> tuple[float, float, float]: ...
    @property
    def last_solve(self) -> tuple[int, float, float, int] | None: ...
    @property
    def injected(self) -> int: ...
    @property
    def x_hat(self) -> _F | None: ...
    @property
    def d_hat(self) -> _F | None: ...
    @property
    def innovation(self) -> _F | None: ...
    @property
    def innovation_ok(self) -> bool | None: ...
    def __len__(self) -> int: ...
    def __iter__(self) -> Iterator[Any]: ...

@final
class HorizonStep:
    """A controller's whole step in one call: w ∈ W, the target (cached), the hard solve, the
    soft solve when the hard problem is infeasible, the certificate, the candidate or the held
    input. Works on the given solvers (GIL released)."""

    def __new__(
        cls,
        solver: MpcSolver,
        target: SteadyTargetSolver,
        *,
        x_offset: ArrayLike,
        u_offset: ArrayLike,
        y_offset: ArrayLike,
        n_physical: int,
        feedback: ArrayLike | None = None,
        W: Polytope | Zonotope | None = None,
        tracking: bool = False,
    ) -> HorizonStep: ...
    def step(
        self,
        x_hat: ArrayLike,
        p: ArrayLike,
        fail: int = 0,
        fail_status: str = "injected_failure",
        affine: ArrayLike | None = None,
    ) -> StepOutcome:
        """The step's :class:`StepOutcome` (absolute units); ``affine`` is the known term
        ``c`` of ``x⁺ = A x + B u + c``."""
    def step_measured(
        self,
        y_meas: ArrayLike,
        p: ArrayLike,
        fail: int = 0,
        fail_status: str = "injected_failure",
    ) -> StepOutcome:
        """The observer's update, then ``step`` from its estimate with ``c = B_d d̂``; the
        outcome's ``x_hat``, ``d_hat``, ``innovation``, ``innovation_ok`` are set."""
    def set_observer(
        self,
        A: ArrayLike,
        B: ArrayLike,
        B_d: ArrayLike,
        C_m: ArrayLike,
        C_d: ArrayLike,
        gain: ArrayLike,
        bound: ArrayLike,
        x0: ArrayLike,
        d0: ArrayLike,
        y_offset_m: ArrayLike,
    ) -> None:
        """Attach the constant-gain observer (model coordinates)."""
    def observer_estimate(self) -> tuple[_F, _F] | None:
        """``(x_hat, d_hat)``, model coordinates (None without an observer)."""
    def set_observer_estimate(
        self, x_hat: ArrayLike, d_hat: ArrayLike, first: bool = False
    ) -> None: ...
    def target(self, p: ArrayLike) -> tuple[str, _F, _F]:
        """``(status, x*_s, u*_s)`` for ``p``, model coordinates (cached)."""
    def certify(
        self, x: ArrayLike, u: ArrayLike, x_target: ArrayLike | None = None
    ) -> tuple[float, float, float]:
        """The certificate (dynamics, outputs, terminal) of a plan, model coordinates."""
    def reset(self) -> None: ...
    def state(self) -> tuple[_F | None, _F | None, _F | None]:
        """``(x_prev, u_prev, plan)``, model coordinates."""
    def set_state(
        self,
        x_prev: ArrayLike | None = None,
        u_prev: ArrayLike | None = None,
        plan: ArrayLike | None = None,
    ) -> None: ...
