"""Type stubs of the private native module ``rempc._core`` (checked by mypy.stubtest)."""

__version__: str
__all__ = ["__version__"]

# ---------------------------------------------------------------- sets, tightening, feedback

# ---------------------------------------------------------------- cost and MPC solver

from typing import Any, final

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ += ["QuadraticResidual", "ResidualCost"]

@final
class QuadraticResidual:
    """r(z, p) = zᵀQz + qᵀz + c − p[param], weighted by ``weight`` in a ResidualCost."""

    def __new__(
        cls, Q: ArrayLike, q: ArrayLike, c: float, param: int | None = None, weight: float = 1.0
    ) -> QuadraticResidual: ...
    @staticmethod
    def product(
        a1: ArrayLike, b1: float, a2: ArrayLike, b2: float, param: int | None = None, weight: float = 1.0
    ) -> QuadraticResidual: ...
    @staticmethod
    def affine(a: ArrayLike, b: float, param: int | None = None, weight: float = 1.0) -> QuadraticResidual: ...
    def compose_affine(self, S: ArrayLike, s0: ArrayLike) -> QuadraticResidual: ...
    def value(self, z: ArrayLike, p: ArrayLike) -> float: ...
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

@final
class ResidualCost:
    """l(z, p) = Σ_i w_i r_i(z, p)²."""

    def __new__(cls, residuals: list[QuadraticResidual], n_params: int) -> ResidualCost: ...
    def value(self, z: ArrayLike, p: ArrayLike) -> float: ...
    def residuals(self, z: ArrayLike, p: ArrayLike) -> NDArray[np.float64]: ...
    def jacobian(self, z: ArrayLike, p: ArrayLike) -> NDArray[np.float64]: ...
    def compose_affine(self, S: ArrayLike, s0: ArrayLike) -> ResidualCost: ...
    @property
    def terms(self) -> list[QuadraticResidual]: ...
    @property
    def dim(self) -> int: ...
    @property
    def n_params(self) -> int: ...
    def __len__(self) -> int: ...

__all__ += ["MpcSolver", "SteadyTargetSolver"]

@final
class MpcSolver:
    """The horizon problem, built once; ``solve`` returns a dict (``status`` a string)."""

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
    ) -> MpcSolver: ...
    def set_offsets(self, stage_offsets: ArrayLike, steady_offsets: ArrayLike) -> None: ...
    def solve(
        self, x0: ArrayLike, p: ArrayLike, x_target: ArrayLike, u_target: ArrayLike, soft: bool = False
    ) -> dict[str, Any]: ...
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
    def solve(self, steady_offsets: ArrayLike, p: ArrayLike, z_init: ArrayLike | None = None) -> dict[str, Any]: ...
