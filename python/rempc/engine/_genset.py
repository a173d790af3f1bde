"""The full-order genset model: right-hand side, outputs, simulation and steady states."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np
from scipy.optimize import brentq

from rempc.errors import DimensionError, DomainError, InfeasibleError, SolverError

from ._equations import NUMPY_OPS, OUTPUT_NAMES, casadi_ops, model_equations
from ._params import KRPM, RPM, GensetParams, Limits
from ._validate import (
    INPUT_NAMES,
    STATE_NAMES,
    as_batch,
    as_positive_float,
    as_vector,
    check_input_domain,
    check_state_domain,
)

__all__ = ["Genset", "GensetOutputs", "SteadyState"]

#: Largest RK4 sub-step of :meth:`Genset.step`, s (docs/genset.md §4: at most 1 ms).
MAX_SUBSTEP = 1.0e-3


@dataclass(frozen=True)
class GensetOutputs:
    """Algebraic signals of the genset at a state and input (SI units).

    Each field is a float for a single point or an array of the batch shape.

    Attributes
    ----------
    tau_eng : float or ndarray
        Engine brake torque, Nm.
    power : float or ndarray
        Brake power ``omega_e tau_eng``, W.
    mdot_f : float or ndarray
        Fuel mass flow, kg/s (the fuel map of the economic cost).
    lam : float or ndarray
        Air-fuel ratio ``W_ei / (AFs W_f)``.
    W_c, W_ei, W_f, W_t : float or ndarray
        Compressor, engine-in (air), fuel and turbine mass flows, kg/s.
    T_em, T_e : float or ndarray
        Exhaust manifold and cylinder-out temperatures, K.
    eta_c, eta_t, eta_vol, eta_ig : float or ndarray
        Compressor, turbine (mechanical included), volumetric and gross indicated efficiency.
    P_c, P_t : float or ndarray
        Compressor power and turbine power times mechanical efficiency, W.
    Pi_c, Pi_t : float or ndarray
        Compressor (``p_im/p_amb``) and turbine (``p_es/p_em``) pressure ratios.
    BSR : float or ndarray
        Turbine blade speed ratio.
    m_inj : float or ndarray
        Injected fuel per cylinder and cycle, kg.
    afr_margin : float or ndarray
        Smoke-limit margin ``W_ei - lambda_min AFs W_f``, kg/s (>= 0 iff lambda >= lambda_min).
    """

    tau_eng: Any
    power: Any
    mdot_f: Any
    lam: Any
    W_c: Any
    W_ei: Any
    W_f: Any
    W_t: Any
    T_em: Any
    T_e: Any
    eta_c: Any
    eta_t: Any
    eta_vol: Any
    eta_ig: Any
    P_c: Any
    P_t: Any
    Pi_c: Any
    Pi_t: Any
    BSR: Any
    m_inj: Any
    afr_margin: Any

    def as_dict(self) -> dict[str, Any]:
        """Return the outputs as a ``{name: value}`` dict."""
        return {k: getattr(self, k) for k in OUTPUT_NAMES}


@dataclass(frozen=True)
class SteadyState:
    """An equilibrium of the full genset model.

    Attributes
    ----------
    x : ndarray, shape (5,)
        State ``[omega_e (rad/s), p_im (Pa), p_em (Pa), omega_t (rad/s), x_vgt (%)]``.
    u : ndarray, shape (3,)
        Input ``[t_delta (ms), tau_load (Nm), u_vgt (%)]``; ``u_vgt == x_vgt``.
    outputs : GensetOutputs
        The algebraic signals at ``(x, u)``.
    power_kw, speed_rpm, turbo_krpm : float
        Brake power (kW), engine speed (rpm), turbo speed (krpm).
    bsfc : float
        Brake specific fuel consumption, g/kWh.
    optimised : tuple of str
        Which of ``"speed"``, ``"vgt"`` were free and chosen fuel-optimally.
    violations : tuple of str
        Bounds or the smoke limit that the point violates (empty when admissible).
    """

    x: np.ndarray
    u: np.ndarray
    outputs: GensetOutputs
    power_kw: float
    speed_rpm: float
    turbo_krpm: float
    bsfc: float
    optimised: tuple[str, ...] = ()
    violations: tuple[str, ...] = field(default=())

    @property
    def lam(self) -> float:
        """Air-fuel ratio lambda."""
        return float(self.outputs.lam)

    @property
    def mdot_f(self) -> float:
        """Fuel flow, kg/s."""
        return float(self.outputs.mdot_f)

    @property
    def admissible(self) -> bool:
        """True when every bound and the smoke limit hold."""
        return not self.violations


class Genset:
    """Mean value model of the series-hybrid diesel genset (docs/genset.md).

    State ``x = [omega_e, p_im, p_em, omega_t, x_vgt]`` in rad/s, Pa, Pa, rad/s, %;
    input ``u = [t_delta, tau_load, u_vgt]`` in ms, Nm, %.

    Parameters
    ----------
    params : GensetParams, optional
        Physical parameters; the documented defaults when omitted.
    limits : Limits, optional
        Operating limits (Table I of the paper, smoke limit, power range).

    Examples
    --------
    >>> from rempc.engine import Genset
    >>> g = Genset()
    >>> ss = g.steady_state(40.0)
    >>> round(ss.power_kw, 6)
    40.0
    >>> x1 = g.step(ss.x, ss.u, 0.1)
    >>> bool(abs(x1[0] - ss.x[0]) < 1e-6)
    True
    """

    state_names = STATE_NAMES
    input_names = INPUT_NAMES
    output_names = OUTPUT_NAMES

    def __init__(self, params: GensetParams | None = None, limits: Limits | None = None) -> None:
        if params is None:
            params = GensetParams()
        if limits is None:
            limits = Limits()
        if not isinstance(params, GensetParams):
            raise TypeError(f"params must be a GensetParams, got {type(params).__name__}")
        if not isinstance(limits, Limits):
            raise TypeError(f"limits must be a Limits, got {type(limits).__name__}")
        self._p = params
        self._lim = limits
        self._steppers: dict[int, Any] = {}

    def __repr__(self) -> str:
        return f"Genset(params={self._p!r}, limits={self._lim!r})"

    @property
    def params(self) -> GensetParams:
        """The physical parameters."""
        return self._p

    @property
    def limits(self) -> Limits:
        """The operating limits."""
        return self._lim

    # ------------------------------------------------------------------ symbolic model
    @cached_property
    def _sym(self) -> dict[str, Any]:
        import casadi as ca

        x = ca.SX.sym("x", 5)
        u = ca.SX.sym("u", 3)
        xd, out = model_equations(
            [x[i] for i in range(5)],
            [u[i] for i in range(3)],
            self._p,
            casadi_ops(),
            self._lim.lambda_min,
        )
        xdot = ca.vertcat(*xd)
        y = ca.vertcat(*[out[k] for k in OUTPUT_NAMES])
        return {
            "x": x,
            "u": u,
            "xdot": xdot,
            "y": y,
            "f": ca.Function("genset_rhs", [x, u], [xdot], ["x", "u"], ["xdot"]),
            "out": ca.Function("genset_outputs", [x, u], [y], ["x", "u"], ["y"]),
            "jac": ca.Function(
                "genset_jac",
                [x, u],
                [ca.jacobian(xdot, x), ca.jacobian(xdot, u)],
                ["x", "u"],
                ["A", "B"],
            ),
        }

    @property
    def casadi_rhs(self) -> Any:
        """CasADi ``Function (x[5], u[3]) -> xdot[5]`` of the model (built once, cached)."""
        return self._sym["f"]

    @property
    def casadi_outputs(self) -> Any:
        """CasADi ``Function (x[5], u[3]) -> y`` with the signals of :data:`output_names`."""
        return self._sym["out"]

    # ------------------------------------------------------------------ numeric model
    def _validate_xu(self, x: Any, u: Any) -> tuple[np.ndarray, np.ndarray]:
        xa = as_batch("x", x, 5)
        ua = as_batch("u", u, 3)
        try:
            np.broadcast_shapes(xa.shape[:-1], ua.shape[:-1])
        except ValueError as exc:
            raise DimensionError(
                f"x batch shape {xa.shape[:-1]} and u batch shape {ua.shape[:-1]} do not broadcast"
            ) from exc
        check_state_domain(xa, "x")
        check_input_domain(ua, "u")
        return xa, ua

    def rhs(self, x: Any, u: Any) -> np.ndarray:
        """Right-hand side ``dx/dt = f(x, u)`` of the model.

        Parameters
        ----------
        x : array_like, shape (5,) or (..., 5)
            State(s), rad/s, Pa, Pa, rad/s, %.
        u : array_like, shape (3,) or (..., 3)
            Input(s), ms, Nm, %; batch shapes broadcast against ``x``.

        Returns
        -------
        ndarray
            ``dx/dt`` with the broadcast batch shape and a last axis of 5.

        Raises
        ------
        DimensionError
            If the last axis of ``x`` is not 5 or of ``u`` not 3, or a value is not finite.
        DomainError
            If a speed or pressure is not positive, or an input outside its physical range.

        Examples
        --------
        >>> import numpy as np
        >>> from rempc.engine import Genset
        >>> g = Genset()
        >>> ss = g.steady_state(20.0)
        >>> bool(np.allclose(g.rhs(ss.x, ss.u) / np.array([100, 1e5, 1e5, 1e3, 10]), 0, atol=1e-6))
        True
        """
        xa, ua = self._validate_xu(x, u)
        xd, _ = model_equations(
            np.moveaxis(xa, -1, 0), np.moveaxis(ua, -1, 0), self._p, NUMPY_OPS, self._lim.lambda_min
        )
        return np.stack(np.broadcast_arrays(*xd), axis=-1)

    def outputs(self, x: Any, u: Any) -> GensetOutputs:
        """Algebraic signals (torque, power, flows, lambda, temperatures, efficiencies).

        Parameters
        ----------
        x : array_like, shape (5,) or (..., 5)
            State(s).
        u : array_like, shape (3,) or (..., 3)
            Input(s).

        Returns
        -------
        GensetOutputs
            Floats for a single point, arrays of the batch shape otherwise.

        Raises
        ------
        DimensionError, DomainError
            As :meth:`rhs`.

        Examples
        --------
        >>> from rempc.engine import Genset
        >>> g = Genset()
        >>> ss = g.steady_state(57.0)
        >>> y = g.outputs(ss.x, ss.u)
        >>> bool(y.lam >= 1.4 - 1e-6) and round(y.power / 1e3, 6) == 57.0
        True
        """
        xa, ua = self._validate_xu(x, u)
        _, out = model_equations(
            np.moveaxis(xa, -1, 0), np.moveaxis(ua, -1, 0), self._p, NUMPY_OPS, self._lim.lambda_min
        )
        shape = np.broadcast_shapes(xa.shape[:-1], ua.shape[:-1])
        vals = {}
        for k in OUTPUT_NAMES:
            v = np.broadcast_to(np.asarray(out[k], dtype=float), shape)
            vals[k] = float(v) if shape == () else np.array(v)
        return GensetOutputs(**vals)

    def jacobian(self, x: Any, u: Any) -> tuple[np.ndarray, np.ndarray]:
        """Continuous-time Jacobians ``(df/dx, df/du)`` by CasADi AD.

        Parameters
        ----------
        x : array_like, shape (5,)
        u : array_like, shape (3,)

        Returns
        -------
        A : ndarray, shape (5, 5)
        B : ndarray, shape (5, 3)
        """
        xa = as_vector("x", x, 5)
        ua = as_vector("u", u, 3)
        check_state_domain(xa)
        check_input_domain(ua)
        A, B = self._sym["jac"](xa, ua)
        return np.array(A), np.array(B)

    def time_constants(self, x: Any, u: Any) -> list[tuple[float, str]]:
        """Time constants of the linearised model with the inputs frozen.

        Parameters
        ----------
        x : array_like, shape (5,)
        u : array_like, shape (3,)

        Returns
        -------
        list of (float, str)
            ``(tau, state)`` pairs sorted from fast to slow: ``tau = -1/Re(lambda)`` in s for
            each eigenvalue, paired with the state that participates most in it (largest
            the participation factor). Unstable modes get a negative ``tau``.
        """
        A, _ = self.jacobian(x, u)
        lam, V = np.linalg.eig(A)
        W = np.linalg.inv(V)  # rows: left eigenvectors
        part = np.abs(V * W.T)  # participation factors, part[state, mode]
        res = []
        for i in range(5):
            j = int(np.argmax(part[:, i]))
            res.append((float(-1.0 / lam[i].real), STATE_NAMES[j]))
        return sorted(res, key=lambda t: abs(t[0]))

    # ------------------------------------------------------------------ simulation
    def _stepper(self, n_sub: int) -> Any:
        f = self._steppers.get(n_sub)
        if f is None:
            import casadi as ca

            sym = self._sym
            x, u = sym["x"], sym["u"]
            dt = ca.SX.sym("dt")
            h = dt / n_sub
            fx = sym["f"]
            k1 = fx(x, u)
            k2 = fx(x + h / 2 * k1, u)
            k3 = fx(x + h / 2 * k2, u)
            k4 = fx(x + h * k3, u)
            rk4 = ca.Function("rk4", [x, u, dt], [x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)])
            xs = x
            for _ in range(n_sub):
                xs = rk4(xs, u, dt)
            f = ca.Function(f"genset_step_{n_sub}", [x, u, dt], [xs])
            self._steppers[n_sub] = f
        return f

    def step(self, x: Any, u: Any, dt: float = 0.1) -> np.ndarray:
        """Advance the model over one zero-order-hold interval.

        Classical RK4 with ``ceil(dt / 1 ms)`` equal sub-steps (the manifold modes have time
        constants of 5-26 ms, so RK4 at 1 ms is accurate to about 1e-8 relative; a test checks
        it against scipy's Radau). The step is one call of a CasADi function built once per
        sub-step count, so a 60 s run at 0.1 s costs about half a second of CPU.

        Parameters
        ----------
        x : array_like, shape (5,)
            State at the start of the interval.
        u : array_like, shape (3,)
            Input held over the interval.
        dt : float, optional
            Interval length, s (default 0.1).

        Returns
        -------
        ndarray, shape (5,)
            State at the end of the interval.

        Raises
        ------
        DimensionError
            If ``x`` or ``u`` has the wrong shape or a non-finite entry.
        InvalidArgumentError
            If ``dt`` is not a positive number.
        DomainError
            If a speed or pressure of ``x`` is not positive, ``u`` is outside its physical
            range, or the state leaves the physical domain during the step.

        Examples
        --------
        >>> from rempc.engine import Genset
        >>> g = Genset()
        >>> ss = g.steady_state(20.0)
        >>> u = ss.u.copy(); u[0] += 0.05          # more fuel
        >>> bool(g.step(ss.x, u)[0] > ss.x[0])     # the engine speeds up
        True
        """
        xa = as_vector("x", x, 5)
        ua = as_vector("u", u, 3)
        h = as_positive_float("dt", dt)
        check_state_domain(xa, "x")
        check_input_domain(ua, "u")
        n_sub = max(1, math.ceil(h / MAX_SUBSTEP - 1e-9))
        xn = np.array(self._stepper(n_sub)(xa, ua, h)).ravel()
        check_state_domain(xn, f"the state after step(dt={h})")
        return xn

    def simulate(self, x0: Any, u_seq: Any, dt: float = 0.1) -> np.ndarray:
        """Simulate a zero-order-hold input sequence.

        Parameters
        ----------
        x0 : array_like, shape (5,)
            Initial state.
        u_seq : array_like, shape (K, 3)
            Inputs, one row per interval.
        dt : float, optional
            Interval length, s.

        Returns
        -------
        ndarray, shape (K + 1, 5)
            States at the interval boundaries, ``x0`` first.

        Raises
        ------
        DimensionError, DomainError
            As :meth:`step`.
        """
        xs = [as_vector("x0", x0, 5)]
        U = np.asarray(u_seq, dtype=float)
        if U.ndim != 2 or U.shape[1] != 3:
            raise DimensionError(f"u_seq must have shape (K, 3), got {U.shape}")
        for k in range(U.shape[0]):
            xs.append(self.step(xs[-1], U[k], dt))
        return np.array(xs)

    # ------------------------------------------------------------------ equilibria
    def _out_vec(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        return np.array(self._sym["out"](x, u)).ravel()

    def _idx(self, name: str) -> int:
        return OUTPUT_NAMES.index(name)

    def manifold(
        self, omega_e: float, omega_t: float, x_vgt: float, t_delta: float
    ) -> tuple[float, float]:
        """Quasi-steady manifold pressures (docs/genset.md §5, step 1).

        Solves ``W_c(p_im, omega_t) = W_ei(p_im, omega_e)`` for ``p_im`` (a bracketed 1-D
        root: compressor flow falls and engine flow rises with ``p_im``), then
        ``W_ei + W_f = W_t(p_em, ...)`` for ``p_em`` (turbine flow rises with ``p_em``).

        Parameters
        ----------
        omega_e, omega_t : float
            Engine and turbo speeds, rad/s.
        x_vgt : float
            VGT position, %.
        t_delta : float
            Injection duration, ms.

        Returns
        -------
        p_im, p_em : float
            Pa.

        Raises
        ------
        DomainError
            When no equilibrium pressure exists for these speeds (the turbo is too slow to
            supply the air the engine draws at ambient pressure ratio).
        """
        p = self._p
        iWc, iWei, iWf, iWt = (self._idx(k) for k in ("W_c", "W_ei", "W_f", "W_t"))
        u = np.array([t_delta, 0.0, x_vgt])

        def g1(pim: float) -> float:
            y = self._out_vec(np.array([omega_e, pim, p.p_amb, omega_t, x_vgt]), u)
            return y[iWc] - y[iWei]

        lo, hi = p.p_amb, 6.0 * p.p_amb
        glo = g1(lo)
        if glo < 0.0:
            raise DomainError(
                f"no intake-manifold equilibrium: at omega_t = {omega_t:.1f} rad/s the compressor "
                f"cannot supply the air the engine draws at omega_e = {omega_e:.1f} rad/s"
            )
        p_im = brentq(g1, lo, hi, xtol=1e-6, rtol=1e-13)

        def g2(pem: float) -> float:
            y = self._out_vec(np.array([omega_e, p_im, pem, omega_t, x_vgt]), u)
            return y[iWei] + y[iWf] - y[iWt]

        lo, hi = p.p_es * (1.0 + 1e-9), 20.0 * p.p_amb
        if g2(hi) > 0.0:
            raise DomainError("no exhaust-manifold equilibrium below 20 bar")
        p_em = brentq(g2, lo, hi, xtol=1e-6, rtol=1e-13)
        return float(p_im), float(p_em)

    def _equilibrium(
        self, omega_e: float, x_vgt: float, tau: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """Equilibrium at given speed, VGT and load torque (nested bracketed roots)."""
        p = self._p
        it = self._idx("tau_eng")
        ipt, ipc = self._idx("P_t"), self._idx("P_c")
        cache: dict[str, Any] = {}

        def inner(w_t: float) -> tuple[float, float, float]:
            def g_tau(td: float) -> float:
                p_im, p_em = self.manifold(omega_e, w_t, x_vgt, td)
                cache["p"] = (p_im, p_em)
                y = self._out_vec(
                    np.array([omega_e, p_im, p_em, w_t, x_vgt]), np.array([td, tau, x_vgt])
                )
                return y[it] - tau

            td = brentq(g_tau, p.t_0 * 1e3 + 1e-6, 1.6, xtol=1e-7, rtol=1e-7)
            p_im, p_em = self.manifold(omega_e, w_t, x_vgt, td)
            return td, p_im, p_em

        def g_turbo(w_t: float) -> float:
            td, p_im, p_em = inner(w_t)
            y = self._out_vec(
                np.array([omega_e, p_im, p_em, w_t, x_vgt]), np.array([td, tau, x_vgt])
            )
            return (y[ipt] - y[ipc]) / 1e3

        # bracket the turbo balance: scan upward from a slow turbo
        grid = np.linspace(30.0, 250.0, 23) * KRPM
        prev_w, prev_g = None, None
        w_root = None
        for w in grid:
            try:
                gv = g_turbo(float(w))
            except (DomainError, ValueError):
                prev_w, prev_g = None, None
                continue
            if prev_g is not None and prev_g > 0.0 >= gv:
                w_root = brentq(g_turbo, prev_w, float(w), xtol=1e-3, rtol=1e-7)
                break
            prev_w, prev_g = float(w), gv
        if w_root is None:
            raise SolverError(
                f"no turbocharger equilibrium found at omega_e = {omega_e:.1f} rad/s, "
                f"x_vgt = {x_vgt:.1f} %, tau_load = {tau:.1f} Nm"
            )
        td, p_im, p_em = inner(w_root)
        z = np.array([p_im / 1e5, p_em / 1e5, w_root / 1e4, td])
        # Newton polish of the four equilibrium equations with the exact Jacobian
        return self._newton_equilibrium(omega_e, x_vgt, tau, z)

    @cached_property
    def _eq_newton(self) -> Any:
        import casadi as ca

        z = ca.SX.sym("z", 4)
        par = ca.SX.sym("par", 3)
        x = ca.vertcat(par[0], z[0] * 1e5, z[1] * 1e5, z[2] * 1e4, par[1])
        u = ca.vertcat(z[3], par[2], par[1])
        xd = self._sym["f"](x, u)
        r = ca.vertcat(xd[0] * self._p.J_e / 100.0, xd[1] / 1e6, xd[2] / 1e6, xd[3] / 1e3)
        return ca.Function("genset_eq", [z, par], [r, ca.jacobian(r, z)])

    def _make_ss(self, x: np.ndarray, u: np.ndarray, optimised: tuple[str, ...]) -> SteadyState:
        out = self.outputs(x, u)
        lim = self._lim
        v = []
        tol = 1e-6
        checks = [
            ("omega_e", x[0], lim.omega_e),
            ("omega_t", x[3], lim.omega_t),
            ("t_delta", u[0], lim.t_delta),
            ("tau_load", u[1], lim.tau_load),
            ("u_vgt", u[2], lim.u_vgt),
        ]
        for name, val, (lo, hi) in checks:
            span = hi - lo
            if val < lo - tol * span or val > hi + tol * span:
                v.append(f"{name} = {val:.6g} outside [{lo:.6g}, {hi:.6g}]")
        if out.lam < lim.lambda_min - 1e-6:
            v.append(f"lambda = {out.lam:.4f} < {lim.lambda_min}")
        power = float(out.power)
        bsfc = float(out.mdot_f) * 3.6e9 / power if power > 0 else math.inf
        return SteadyState(
            x=x,
            u=u,
            outputs=out,
            power_kw=power / 1e3,
            speed_rpm=float(x[0] / RPM),
            turbo_krpm=float(x[3] / KRPM),
            bsfc=bsfc,
            optimised=optimised,
            violations=tuple(v),
        )

    @cached_property
    def _ss_nlp(self) -> Any:
        import casadi as ca

        sym = self._sym
        z = ca.SX.sym("z", 7)  # [w_e, p_im, p_em, w_t, x_vgt, t_d, tau] scaled
        scale = np.array([200.0, 1e5, 1e5, 1e4, 10.0, 1.0, 100.0])
        zz = z * scale
        x = zz[0:5]
        u = ca.vertcat(zz[5], zz[6], zz[4])
        P = ca.SX.sym("P")
        xd = sym["f"](x, u)
        y = sym["out"](x, u)
        g = ca.vertcat(
            xd[0] * self._p.J_e / 100.0,
            xd[1] / 1e6,
            xd[2] / 1e6,
            xd[3] / 1e3,
            (x[0] * u[1] - P) / 1e4,
            y[self._idx("afr_margin")] * 100.0,
        )
        obj = y[self._idx("mdot_f")] * 1e3
        nlp = {"x": z, "p": P, "f": obj, "g": g}
        opts: dict[str, bool | int | float | str] = {
            "ipopt.print_level": 0,
            "print_time": False,
            "ipopt.sb": "yes",
            "ipopt.tol": 1e-10,
            "ipopt.constr_viol_tol": 1e-10,
            "ipopt.max_iter": 200,
        }
        return ca.nlpsol("genset_ss", "ipopt", nlp, opts), scale

    def steady_state(
        self,
        power_kw: float,
        speed_rpm: float | None = None,
        vgt: float | None = None,
        *,
        check: bool = True,
    ) -> SteadyState:
        """Equilibrium delivering a requested brake power.

        With ``speed_rpm`` and ``vgt`` given it is the (unique on the normal turbo branch)
        equilibrium at that speed and VGT position. With either left free it is the
        fuel-optimal equilibrium: minimal ``mdot_f`` subject to every bound of Table I
        (engine and turbo speed, ``t_delta``, ``tau_load``, ``u_vgt``) and ``lambda >=
        lambda_min``, solved with IPOPT on the full model's equilibrium equations.

        Parameters
        ----------
        power_kw : float
            Requested brake power, kW (envelope: 20-57 kW).
        speed_rpm : float, optional
            Engine speed, rpm (1500-2500); free when omitted.
        vgt : float, optional
            VGT position, % (65-85); free when omitted.
        check : bool, optional
            When True (default) a request outside the envelope raises :class:`DomainError`,
            and a fixed-speed-and-VGT equilibrium that violates a bound raises
            :class:`InfeasibleError`. When False the point is computed anyway and the
            violations are listed in :attr:`SteadyState.violations`.

        Returns
        -------
        SteadyState

        Raises
        ------
        DomainError
            Request outside the envelope (``check=True``).
        InvalidArgumentError
            ``power_kw`` or ``speed_rpm`` not a finite positive number.
        InfeasibleError
            No admissible equilibrium satisfies the bounds and the smoke limit.
        SolverError
            The equilibrium equations could not be solved.

        Examples
        --------
        >>> from rempc.engine import Genset
        >>> g = Genset()
        >>> ss = g.steady_state(20.0)
        >>> round(ss.speed_rpm)
        1500
        >>> ss = g.steady_state(40.0, speed_rpm=2000, vgt=65)
        >>> ss.x.shape, ss.u.shape
        ((5,), (3,))
        """
        lim = self._lim
        P = as_positive_float("power_kw", power_kw) * 1e3
        if check and not (lim.power[0] * (1 - 1e-9) <= P <= lim.power[1] * (1 + 1e-9)):
            raise DomainError(
                f"power_kw = {P / 1e3:g} is outside the envelope "
                f"[{lim.power[0] / 1e3:g}, {lim.power[1] / 1e3:g}] kW"
            )
        w_fix = None
        if speed_rpm is not None:
            w_fix = as_positive_float("speed_rpm", speed_rpm) * RPM
            lo, hi = lim.omega_e
            if check and not (lo * (1 - 1e-9) <= w_fix <= hi * (1 + 1e-9)):
                raise DomainError(
                    f"speed_rpm = {speed_rpm:g} is outside the envelope "
                    f"[{lo / RPM:g}, {hi / RPM:g}] rpm"
                )
        v_fix = None
        if vgt is not None:
            v_fix = float(vgt)
            if not math.isfinite(v_fix) or not 0.0 <= v_fix <= 100.0:
                raise DomainError(f"vgt must be a position in [0, 100] %, got {vgt!r}")
            lo, hi = lim.u_vgt
            if check and not (lo - 1e-9 <= v_fix <= hi + 1e-9):
                raise DomainError(f"vgt = {vgt:g} is outside the envelope [{lo:g}, {hi:g}] %")

        if w_fix is not None and v_fix is not None:
            x, u = self._equilibrium(w_fix, v_fix, P / w_fix)
            ss = self._make_ss(x, u, ())
            if check and ss.violations:
                raise InfeasibleError(
                    f"the equilibrium for {P / 1e3:g} kW at {speed_rpm:g} rpm and VGT {v_fix:g} % "
                    f"violates: {'; '.join(ss.violations)}"
                )
            return ss
        return self._optimal_ss(P, w_fix, v_fix)

    def _optimal_ss(self, P: float, w_fix: float | None, v_fix: float | None) -> SteadyState:
        lim = self._lim
        solver, scale = self._ss_nlp
        optimised = tuple(n for n, fx in (("speed", w_fix), ("vgt", v_fix)) if fx is None)
        lbz = np.array(
            [
                lim.omega_e[0],
                0.3e5,
                0.3e5,
                lim.omega_t[0],
                lim.u_vgt[0],
                lim.t_delta[0],
                lim.tau_load[0],
            ]
        )
        ubz = np.array(
            [
                lim.omega_e[1],
                6e5,
                10e5,
                lim.omega_t[1],
                lim.u_vgt[1],
                lim.t_delta[1],
                lim.tau_load[1],
            ]
        )
        if w_fix is not None:
            lbz[0] = ubz[0] = w_fix
        if v_fix is not None:
            lbz[4] = ubz[4] = v_fix
        # starting points: equilibria at a few admissible-looking speeds
        if w_fix is not None:
            speeds = [w_fix]
        else:
            frac = (P - lim.power[0]) / max(lim.power[1] - lim.power[0], 1.0)
            w_lo, w_hi = lim.omega_e
            speeds = [w_lo + (0.1 + 0.3 * frac) * (w_hi - w_lo)]
        vgts = [v_fix] if v_fix is not None else [0.5 * (lim.u_vgt[0] + lim.u_vgt[1])]
        best = None
        errors = []
        for w0 in speeds:
            for v0 in vgts:
                try:
                    x0, u0 = self._equilibrium(w0, v0, P / w0)
                except (SolverError, DomainError, ValueError) as exc:
                    errors.append(str(exc))
                    if w_fix is None and len(speeds) < 3:
                        speeds.append(w_lo + 0.9 * (w_hi - w_lo))
                    continue
                z0 = np.r_[x0, u0[0], u0[1]] / scale
                z0 = np.clip(z0, lbz / scale, ubz / scale)
                sol = solver(
                    x0=z0,
                    p=P,
                    lbx=lbz / scale,
                    ubx=ubz / scale,
                    lbg=[0, 0, 0, 0, 0, 0],
                    ubg=[0, 0, 0, 0, 0, np.inf],
                )
                stats = solver.stats()
                if not stats.get("success", False):
                    errors.append(str(stats.get("return_status")))
                    continue
                z = np.array(sol["x"]).ravel() * scale
                f = float(sol["f"])
                if best is None or f < best[0]:
                    best = (f, z)
        if best is None:
            status = "; ".join(errors)
            if any("Infeasible" in e for e in errors):
                raise InfeasibleError(
                    f"no admissible equilibrium delivers {P / 1e3:g} kW within the bounds and "
                    f"lambda >= {lim.lambda_min} ({status})"
                )
            raise SolverError(f"steady-state optimisation failed for {P / 1e3:g} kW ({status})")
        z = best[1]
        # snap speed and VGT onto their bounds when IPOPT left them a hair outside, and
        # re-solve the equilibrium there with Newton (exact steady state, exact bounds)
        w = float(np.clip(z[0], lbz[0], ubz[0]))
        v = float(np.clip(z[4], lbz[4], ubz[4]))
        x, u = self._newton_equilibrium(
            w, v, P / w, np.array([z[1] / 1e5, z[2] / 1e5, z[3] / 1e4, z[5]])
        )
        return self._make_ss(x, u, optimised)

    def _newton_equilibrium(
        self, omega_e: float, x_vgt: float, tau: float, z: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        fun = self._eq_newton
        par = np.array([omega_e, x_vgt, tau])
        r = np.full(4, np.inf)
        for _ in range(30):
            r_dm, J = fun(z, par)
            r = np.array(r_dm).ravel()
            if np.max(np.abs(r)) < 1e-13:
                break
            z = z - np.linalg.solve(np.array(J), r)
        if not np.max(np.abs(r)) < 1e-8:
            raise SolverError(
                f"equilibrium Newton iteration did not converge (residual {np.max(np.abs(r)):.2e})"
            )
        x = np.array([omega_e, z[0] * 1e5, z[1] * 1e5, z[2] * 1e4, x_vgt])
        u = np.array([z[3], tau, x_vgt])
        return x, u
