"""Model reduction (docs/genset.md §5): quasi-steady manifolds, linearisation, ZOH discretisation.

Coordinates
-----------
Reduced state ``x = [omega_e (rad/s), omega_t (rad/s), x_vgt (%)]``, input
``u = [t_delta (ms), tau_load (Nm), u_vgt (%)]``, ``z = [x; u]`` (6,). *Absolute*
coordinates are these physical values; *deviation* coordinates are ``dx = x - x_op``,
``du = u - u_op``, ``dy = y - y_op`` about the operating point of a :class:`ReducedModel`.
The linear model is

    dx_{k+1} = A dx_k + B du_k,      dy_k = C dx_k + D du_k,

and absolute predictions are ``x_{k+1} = x_op + A (x_k - x_op) + B (u_k - u_op)`` (the
operating point is an equilibrium, so no affine term remains).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.linalg

from rempc.errors import DimensionError, DomainError, InvalidArgumentError, SolverError

from ._genset import Genset, GensetOutputs, SteadyState
from ._validate import as_positive_float, as_vector

__all__ = ["ReducedModel", "reduce", "REDUCED_STATE_NAMES", "LINEAR_OUTPUT_NAMES"]

#: Names of the reduced states.
REDUCED_STATE_NAMES = ("omega_e", "omega_t", "x_vgt")
#: Names of the inputs.
INPUT_NAMES = ("t_delta", "tau_load", "u_vgt")
#: Outputs linearised by :func:`reduce`, in the row order of ``ReducedModel.C``/``D``.
LINEAR_OUTPUT_NAMES = (
    "omega_e",
    "omega_t",
    "x_vgt",
    "t_delta",
    "tau_load",
    "u_vgt",
    "tau_eng",
    "mdot_f",
    "afr_margin",
    "power",
    "lam",
    "p_im",
    "p_em",
)
#: Which full-model signal each nonlinear output is (index into the state or output vector).
_FULL_STATE_ROWS = (0, 3, 4)  # omega_e, omega_t, x_vgt in the full state


class _ReducedSymbolic:
    """CasADi pieces of the reduced model of one genset (built once per genset)."""

    def __init__(self, genset: Genset) -> None:
        import casadi as ca

        sym = genset._sym
        f, out = sym["f"], sym["out"]
        names = genset.output_names
        xr = ca.SX.sym("xr", 3)
        u = ca.SX.sym("u", 3)
        pq = ca.SX.sym("pq", 2)  # [p_im, p_em] / 1e5
        x = ca.vertcat(xr[0], pq[0] * 1e5, pq[1] * 1e5, xr[1], xr[2])
        y = out(x, u)
        res = ca.vertcat(
            (y[names.index("W_c")] - y[names.index("W_ei")]) * 100.0,
            (y[names.index("W_ei")] + y[names.index("W_f")] - y[names.index("W_t")]) * 100.0,
        )
        self.residual = ca.Function("manifold_res", [pq, xr, u], [res])
        rf = ca.rootfinder(
            "manifold",
            "newton",
            {"x": pq, "p": ca.vertcat(xr, u), "g": res},
            {"abstol": 1e-13, "max_iter": 40, "error_on_fail": True},
        )
        # MX graph: (guess, xr, u) -> reduced rhs, outputs, pressures; AD goes through the
        # implicit function (CasADi differentiates the rootfinder by the implicit function
        # theorem)
        Xr = ca.MX.sym("xr", 3)
        U = ca.MX.sym("u", 3)
        G = ca.MX.sym("guess", 2)
        PQ = rf(G, ca.vertcat(Xr, U))
        Xf = ca.vertcat(Xr[0], PQ[0] * 1e5, PQ[1] * 1e5, Xr[1], Xr[2])
        xdot = f(Xf, U)
        fr = ca.vertcat(xdot[0], xdot[3], xdot[4])
        Y = out(Xf, U)
        ylin = ca.vertcat(
            Xr[0],
            Xr[1],
            Xr[2],
            U[0],
            U[1],
            U[2],
            Y[names.index("tau_eng")],
            Y[names.index("mdot_f")],
            Y[names.index("afr_margin")],
            Y[names.index("power")],
            Y[names.index("lam")],
            Xf[1],
            Xf[2],
        )
        self.rhs = ca.Function(
            "reduced_rhs", [G, Xr, U], [fr, PQ], ["guess", "x", "u"], ["xdot", "pq"]
        )
        self.lin = ca.Function(
            "reduced_lin",
            [G, Xr, U],
            [
                ca.jacobian(fr, Xr),
                ca.jacobian(fr, U),
                ca.jacobian(ylin, Xr),
                ca.jacobian(ylin, U),
                ylin,
                fr,
            ],
        )
        self.ylin = ca.Function("reduced_y", [G, Xr, U], [ylin])
        # one RK4 step of the reduced model, pressures re-solved at every stage
        H = ca.MX.sym("h")
        k1, p1 = self.rhs(G, Xr, U)
        k2, p2 = self.rhs(p1, Xr + H / 2 * k1, U)
        k3, p3 = self.rhs(p2, Xr + H / 2 * k2, U)
        k4, p4 = self.rhs(p3, Xr + H * k3, U)
        self.rk4 = ca.Function(
            "reduced_rk4", [G, Xr, U, H], [Xr + H / 6 * (k1 + 2 * k2 + 2 * k3 + k4), p4]
        )


def _symbolic(genset: Genset) -> _ReducedSymbolic:
    s = genset.__dict__.get("_reduced_sym")
    if s is None:
        s = _ReducedSymbolic(genset)
        genset.__dict__["_reduced_sym"] = s
    return s


@dataclass(frozen=True)
class ReducedModel:
    """The controller's model: the genset with quasi-steady manifolds, linearised and sampled.

    Built by :func:`reduce`. States ``x = [omega_e, omega_t, x_vgt]`` (rad/s, rad/s, %),
    inputs ``u = [t_delta, tau_load, u_vgt]`` (ms, Nm, %); matrices act on deviation
    coordinates about ``(x_op, u_op)`` (see the module docstring).

    Attributes
    ----------
    genset : Genset
        The full model it was reduced from.
    dt : float
        Sampling time of ``A``, ``B``, s.
    x_op : ndarray, shape (3,)
        Operating state (absolute).
    u_op : ndarray, shape (3,)
        Operating input (absolute).
    x_full_op : ndarray, shape (5,)
        The operating point as a full state (with its manifold pressures).
    A, B : ndarray, shape (3, 3)
        Zero-order-hold discretisation of ``(Ac, Bc)`` at ``dt``.
    Ac, Bc : ndarray, shape (3, 3)
        Continuous-time Jacobians of the reduced nonlinear model (CasADi AD through the
        implicit manifold function).
    output_names : tuple of str
        Names of the linearised outputs, the rows of ``C``, ``D``, ``y_op``:
        ``omega_e, omega_t, x_vgt`` (rad/s, rad/s, %), ``t_delta, tau_load, u_vgt``
        (ms, Nm, %), ``tau_eng`` (Nm), ``mdot_f`` (kg/s), ``afr_margin`` (kg/s,
        ``W_ei - lambda_min AFs W_f``, >= 0 iff lambda >= lambda_min), ``power`` (W),
        ``lam`` (-), ``p_im``, ``p_em`` (Pa).
    C, D : ndarray, shape (13, 3)
        ``dy = C dx + D du`` for those outputs.
    y_op : ndarray, shape (13,)
        The outputs at the operating point (absolute).
    """

    genset: Genset
    dt: float
    x_op: np.ndarray
    u_op: np.ndarray
    x_full_op: np.ndarray
    A: np.ndarray
    B: np.ndarray
    Ac: np.ndarray
    Bc: np.ndarray
    C: np.ndarray
    D: np.ndarray
    y_op: np.ndarray
    output_names: tuple[str, ...] = LINEAR_OUTPUT_NAMES
    state_names: tuple[str, ...] = REDUCED_STATE_NAMES
    input_names: tuple[str, ...] = INPUT_NAMES
    _cache: dict = field(default_factory=dict, repr=False, compare=False)

    # ------------------------------------------------------------------ coordinates
    @property
    def z_op(self) -> np.ndarray:
        """Operating point ``[x_op; u_op]`` (6,)."""
        return np.r_[self.x_op, self.u_op]

    def to_deviation(self, x: Any, u: Any) -> tuple[np.ndarray, np.ndarray]:
        """Absolute ``(x, u)`` to deviation ``(x - x_op, u - u_op)``.

        Broadcasts over leading axes (``x`` of shape ``(..., 3)``).

        Examples
        --------
        >>> from rempc.engine import Genset, reduce
        >>> rm = reduce(Genset(), 40.0)
        >>> dx, du = rm.to_deviation(rm.x_op, rm.u_op)
        >>> float(abs(dx).max() + abs(du).max())
        0.0
        """
        xa = np.asarray(x, dtype=float)
        ua = np.asarray(u, dtype=float)
        if xa.shape[-1:] != (3,) or ua.shape[-1:] != (3,):
            raise DimensionError(f"x and u must have shape (..., 3), got {xa.shape}, {ua.shape}")
        return xa - self.x_op, ua - self.u_op

    def to_absolute(self, dx: Any, du: Any) -> tuple[np.ndarray, np.ndarray]:
        """Deviation ``(dx, du)`` to absolute ``(x_op + dx, u_op + du)``."""
        dxa = np.asarray(dx, dtype=float)
        dua = np.asarray(du, dtype=float)
        if dxa.shape[-1:] != (3,) or dua.shape[-1:] != (3,):
            raise DimensionError(
                f"dx and du must have shape (..., 3), got {dxa.shape}, {dua.shape}"
            )
        return dxa + self.x_op, dua + self.u_op

    def project(self, x_full: Any) -> np.ndarray:
        """Full state ``(..., 5)`` to reduced state ``(..., 3)`` (drops the pressures)."""
        xf = np.asarray(x_full, dtype=float)
        if xf.shape[-1:] != (5,):
            raise DimensionError(f"x_full must have shape (..., 5), got {xf.shape}")
        return xf[..., list(_FULL_STATE_ROWS)]

    def lift(self, x: Any, u: Any) -> np.ndarray:
        """Reduced state to the full state on the quasi-steady manifold (5,)."""
        xa = as_vector("x", x, 3)
        p_im, p_em = self.manifold(xa, u)
        return np.array([xa[0], p_im, p_em, xa[1], xa[2]])

    # ------------------------------------------------------------------ linear pieces
    def output(self, name: str) -> tuple[np.ndarray, np.ndarray, float]:
        """Linearised output row ``(C_row (3,), D_row (3,), y_op)`` of a named output.

        Raises
        ------
        InvalidArgumentError
            If ``name`` is not one of :attr:`output_names`.
        """
        if name not in self.output_names:
            raise InvalidArgumentError(f"name must be one of {self.output_names}, got {name!r}")
        i = self.output_names.index(name)
        return self.C[i].copy(), self.D[i].copy(), float(self.y_op[i])

    def affine(self, name: str, coords: str = "absolute") -> tuple[np.ndarray, float]:
        """A linearised output as an affine function of ``z = [x; u]``.

        ``y ~ row @ z + offset``. With ``coords="absolute"`` (default) ``z`` and ``y`` are
        absolute; with ``coords="deviation"`` ``z = [dx; du]`` and the offset is ``y_op``
        (so ``y ~ y_op + row @ dz`` is the absolute value). The paper's residuals
        ``omega_e tau_eng / 1000 - P_ref`` and ``Psi mdot_f`` are products and multiples of
        ``affine("omega_e")``, ``affine("tau_eng")`` and ``affine("mdot_f")``.

        Parameters
        ----------
        name : str
            One of :attr:`output_names`.
        coords : {"absolute", "deviation"}
            Coordinates of ``z``.

        Returns
        -------
        row : ndarray, shape (6,)
        offset : float

        Examples
        --------
        >>> import numpy as np
        >>> from rempc.engine import Genset, reduce
        >>> rm = reduce(Genset(), 40.0)
        >>> row, off = rm.affine("tau_eng")
        >>> bool(np.isclose(row @ rm.z_op + off, rm.output("tau_eng")[2]))
        True
        """
        c, d, y0 = self.output(name)
        row = np.r_[c, d]
        if coords == "absolute":
            return row, float(y0 - row @ self.z_op)
        if coords == "deviation":
            return row, float(y0)
        raise InvalidArgumentError(f"coords must be 'absolute' or 'deviation', got {coords!r}")

    def predict(self, x: Any, u: Any) -> np.ndarray:
        """One-step prediction of the linear model in absolute coordinates.

        ``x_op + A (x - x_op) + B (u - u_op)``; ``x`` and ``u`` of shape ``(..., 3)``.
        """
        dx, du = self.to_deviation(x, u)
        return self.x_op + dx @ self.A.T + du @ self.B.T

    def linear_model_parts(
        self, constraints: Any = None, *, augmented: bool = False
    ) -> dict[str, Any]:
        """The pieces a ``rempc.LinearModel(A, B, C, D, Y, W, dt)`` needs, in deviation coordinates.

        Parameters
        ----------
        constraints : OutputConstraints, optional
            When given, ``C``, ``D``, ``H``, ``h`` are the constrained outputs of
            :func:`rempc.engine.constraints` (``Y = {y : H y <= h}``); otherwise ``C``, ``D``
            are this model's linearised outputs and ``H``, ``h`` are absent.
        augmented : bool, optional
            Return the slew-augmented system of docs/method.md §6, ``x~ = [x; u_prev]``:
            ``A~ = [[A, 0], [0, 0]]``, ``B~ = [B; I]``, and ``C~ = [C, C_prev]``. Requires
            ``constraints``. When False and the constraints contain slew rows, they are
            dropped (they cannot be written without ``u_prev``).

        Returns
        -------
        dict
            ``A, B, C, D, dt`` (plus ``H, h, output_names, row_names`` with constraints) and
            ``x_op, u_op, y_op`` to convert back to absolute coordinates (for the augmented
            system ``x_op`` is ``[x_op; u_op]``).

        Raises
        ------
        InvalidArgumentError
            ``augmented=True`` without constraints.
        """
        parts: dict[str, Any] = {"A": self.A.copy(), "B": self.B.copy(), "dt": self.dt}
        if constraints is None:
            if augmented:
                raise InvalidArgumentError("augmented=True needs constraints (the slew rows)")
            parts.update(
                C=self.C.copy(),
                D=self.D.copy(),
                x_op=self.x_op.copy(),
                u_op=self.u_op.copy(),
                y_op=self.y_op.copy(),
                output_names=self.output_names,
            )
            return parts
        oc = constraints if augmented else constraints.without_slew()
        if augmented:
            n, m = 3, 3
            At = np.zeros((n + m, n + m))
            At[:n, :n] = self.A
            Bt = np.vstack([self.B, np.eye(m)])
            Ct, Dt = oc.augmented()
            parts.update(A=At, B=Bt, C=Ct, D=Dt, x_op=np.r_[self.x_op, self.u_op])
        else:
            parts.update(C=oc.C.copy(), D=oc.D.copy(), x_op=self.x_op.copy())
        parts.update(
            u_op=self.u_op.copy(),
            y_op=oc.y_op.copy(),
            H=oc.H.copy(),
            h=oc.h.copy(),
            output_names=oc.output_names,
            row_names=oc.row_names,
        )
        return parts

    # ------------------------------------------------------------------ nonlinear model
    def manifold(self, x: Any, u: Any) -> tuple[float, float]:
        """Quasi-steady manifold pressures ``(p_im, p_em)`` in Pa at reduced ``x`` and ``u``.

        Newton (CasADi) from the last solution, with the bracketed solver of
        :meth:`Genset.manifold` as fallback.

        Raises
        ------
        DimensionError, DomainError
            Bad shapes or values, or no manifold equilibrium for these speeds.
        """
        xa = as_vector("x", x, 3)
        ua = as_vector("u", u, 3)
        self._check(xa, ua)
        pq = self._solve_pq(xa, ua)
        return float(pq[0] * 1e5), float(pq[1] * 1e5)

    def _check(self, x: np.ndarray, u: np.ndarray) -> None:
        if x[0] <= 0 or x[1] <= 0:
            raise DomainError(
                f"x left the model's physical domain: speeds must be > 0, got {x[:2]}"
            )
        if u[0] < 0 or not 0 <= u[2] <= 100:
            raise DomainError("u: t_delta must be >= 0 ms and u_vgt in [0, 100] %")

    def _guess(self) -> np.ndarray:
        return self._cache.get("guess", self.x_full_op[1:3] / 1e5)

    def _solve_pq(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        sym = _symbolic(self.genset)
        try:
            _, pq = sym.rhs(self._guess(), x, u)
            pq = np.array(pq).ravel()
            r = np.array(sym.residual(pq, x, u)).ravel()
            if not (np.all(np.isfinite(pq)) and np.max(np.abs(r)) < 1e-8 and pq.min() > 0):
                raise RuntimeError("newton did not converge")
        except RuntimeError:
            p_im, p_em = self.genset.manifold(x[0], x[1], x[2], u[0])
            pq = np.array([p_im, p_em]) / 1e5
        self._cache["guess"] = pq
        return pq

    def rhs(self, x: Any, u: Any) -> np.ndarray:
        """Reduced nonlinear right-hand side ``dx/dt`` (3,) with quasi-steady pressures.

        Examples
        --------
        >>> import numpy as np
        >>> from rempc.engine import Genset, reduce
        >>> rm = reduce(Genset(), 40.0)
        >>> bool(np.allclose(rm.rhs(rm.x_op, rm.u_op), 0, atol=1e-6))
        True
        """
        xa = as_vector("x", x, 3)
        ua = as_vector("u", u, 3)
        self._check(xa, ua)
        pq = self._solve_pq(xa, ua)
        xf = np.array([xa[0], pq[0] * 1e5, pq[1] * 1e5, xa[1], xa[2]])
        xd = self.genset.rhs(xf, ua)
        return xd[list(_FULL_STATE_ROWS)]

    __call__ = rhs

    def step(self, x: Any, u: Any, dt: float | None = None) -> np.ndarray:
        """Advance the reduced nonlinear model over one ZOH interval (RK4, 10 ms sub-steps).

        Parameters
        ----------
        x : array_like, shape (3,)
        u : array_like, shape (3,)
        dt : float, optional
            Interval, s; defaults to :attr:`dt`.

        Returns
        -------
        ndarray, shape (3,)
        """
        xa = as_vector("x", x, 3)
        ua = as_vector("u", u, 3)
        h = self.dt if dt is None else as_positive_float("dt", dt)
        self._check(xa, ua)
        n = max(1, math.ceil(h / 0.01 - 1e-9))
        sym = _symbolic(self.genset)
        for _ in range(n):
            try:
                xn, pq = sym.rk4(self._guess(), xa, ua, h / n)
                xn = np.array(xn).ravel()
                pq = np.array(pq).ravel()
                if not (np.all(np.isfinite(xn)) and np.all(np.isfinite(pq))):
                    raise RuntimeError("non-finite")
                self._cache["guess"] = pq
            except RuntimeError:
                k1 = self.rhs(xa, ua)
                k2 = self.rhs(xa + h / n / 2 * k1, ua)
                k3 = self.rhs(xa + h / n / 2 * k2, ua)
                k4 = self.rhs(xa + h / n * k3, ua)
                xn = xa + h / n / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            self._check(xn, ua)
            xa = xn
        return xa

    def nonlinear_outputs(self, x: Any, u: Any) -> GensetOutputs:
        """Full-model signals (torque, fuel, lambda, ...) at the reduced point on the manifold."""
        ua = as_vector("u", u, 3)
        return self.genset.outputs(self.lift(x, ua), ua)

    def time_constants(self) -> np.ndarray:
        """Time constants ``-1/Re(eig(Ac))`` of the reduced model, s, fast to slow."""
        ev = np.linalg.eigvals(self.Ac)
        return np.array(sorted(-1.0 / ev.real, key=abs))


def _operating_point(genset: Genset, operating_point: Any) -> tuple[np.ndarray, np.ndarray]:
    if operating_point is None:
        lim = genset.limits
        operating_point = 0.5 * (lim.power[0] + lim.power[1]) / 1e3
    if isinstance(operating_point, SteadyState):
        return operating_point.x.copy(), operating_point.u.copy()
    if isinstance(operating_point, (int, float, np.floating, np.integer)):
        ss = genset.steady_state(float(operating_point))
        return ss.x.copy(), ss.u.copy()
    if isinstance(operating_point, (tuple, list)) and len(operating_point) == 2:
        xo = np.asarray(operating_point[0], dtype=float)
        uo = as_vector("operating_point[1] (u)", operating_point[1], 3)
        if xo.shape == (5,):
            return as_vector("operating_point[0] (x)", xo, 5), uo
        if xo.shape == (3,):
            xo = as_vector("operating_point[0] (x)", xo, 3)
            p_im, p_em = genset.manifold(xo[0], xo[1], xo[2], uo[0])
            return np.array([xo[0], p_im, p_em, xo[1], xo[2]]), uo
        raise DimensionError(f"operating_point[0] must have shape (5,) or (3,), got {xo.shape}")
    raise InvalidArgumentError(
        "operating_point must be None, a power in kW, a SteadyState, or a pair (x, u) with "
        f"x of shape (5,) or (3,); got {type(operating_point).__name__}"
    )


def reduce(genset: Genset, operating_point: Any = None, dt: float = 0.1) -> ReducedModel:
    """Reduce the genset to the controller's linear model (docs/genset.md §5).

    1. Quasi-steady manifolds: ``p_im, p_em`` solve ``W_c = W_ei`` and
       ``W_ei + W_f = W_t`` for given ``(omega_e, omega_t, x_vgt, t_delta)`` (CasADi Newton,
       bracketed fallback).
    2. The reduced nonlinear model has states ``[omega_e, omega_t, x_vgt]``
       (:meth:`ReducedModel.rhs`, :meth:`ReducedModel.step`).
    3. Exact Jacobians by CasADi AD through the implicit manifold function, ZOH
       discretisation by the matrix exponential, and the output rows of
       :data:`LINEAR_OUTPUT_NAMES`.

    Parameters
    ----------
    genset : Genset
        The full model.
    operating_point : float or SteadyState or (x, u), optional
        A power in kW (its fuel-optimal steady state is used), a :class:`SteadyState`, or
        a pair ``(x, u)`` with ``x`` full (5,) or reduced (3,). Default: the fuel-optimal
        steady state at mid power (38.5 kW). A point that is not an equilibrium is allowed
        (the linearisation then has an affine term that this model does not carry; a
        warning-free choice is an equilibrium).
    dt : float, optional
        Sampling time, s (default 0.1).

    Returns
    -------
    ReducedModel

    Raises
    ------
    InvalidArgumentError
        Bad ``operating_point`` type or ``dt``.
    DimensionError, DomainError
        Bad shapes or values, or a point off the physical domain.
    SolverError
        The manifold could not be solved at the operating point.

    Examples
    --------
    >>> from rempc.engine import Genset, reduce
    >>> rm = reduce(Genset(), 40.0)
    >>> rm.A.shape, rm.B.shape, round(float(rm.A[2, 2]), 3)
    ((3, 3), (3, 3), 0.368)
    """
    if not isinstance(genset, Genset):
        raise InvalidArgumentError(f"genset must be a Genset, got {type(genset).__name__}")
    h = as_positive_float("dt", dt)
    xf, uo = _operating_point(genset, operating_point)
    xr = xf[list(_FULL_STATE_ROWS)]
    sym = _symbolic(genset)
    guess = xf[1:3] / 1e5
    try:
        Ac, Bc, Cy, Dy, y0, _f0 = sym.lin(guess, xr, uo)
    except RuntimeError as exc:
        raise SolverError(
            f"manifold equations could not be solved at the operating point: {exc}"
        ) from exc
    Ac, Bc, Cy, Dy = (np.array(M) for M in (Ac, Bc, Cy, Dy))
    y0 = np.array(y0).ravel()
    if not (np.all(np.isfinite(Ac)) and np.all(np.isfinite(Bc))):
        raise SolverError("the linearisation at the operating point is not finite")
    n, m = 3, 3
    M = np.zeros((n + m, n + m))
    M[:n, :n] = Ac
    M[:n, n:] = Bc
    E = scipy.linalg.expm(M * h)
    A, B = E[:n, :n], E[:n, n:]
    pq = np.array(sym.rhs(guess, xr, uo)[1]).ravel()
    x_full = np.array([xr[0], pq[0] * 1e5, pq[1] * 1e5, xr[1], xr[2]])
    rm = ReducedModel(
        genset=genset,
        dt=h,
        x_op=xr.copy(),
        u_op=uo.copy(),
        x_full_op=x_full,
        A=A,
        B=B,
        Ac=Ac,
        Bc=Bc,
        C=Cy,
        D=Dy,
        y_op=y0,
    )
    rm._cache["guess"] = pq
    return rm
