"""The output constraint set Y of the genset controllers (Table I of the paper + smoke limit).

Outputs ``y = C dx + D du + C_prev du_prev`` (deviation coordinates of the reduced model,
``du_prev = u_prev - u_op``) and ``Y = {y : H y <= h}``. Only the VGT slew output uses
``u_prev``: it needs the augmented state ``x~ = [x; u_prev]`` of docs/method.md §6, for which
:meth:`OutputConstraints.augmented` returns ``C~ = [C, C_prev]`` and ``D~ = D``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from rempc.errors import DimensionError, InvalidArgumentError

from ._afr import AfrPolytope, afr_polytope
from ._params import KRPM, RPM
from ._reduce import ReducedModel

__all__ = ["OutputConstraints", "constraints"]


@dataclass(frozen=True)
class OutputConstraints:
    """Constrained outputs and their polytope ``Y = {y : H y <= h}`` (numpy only).

    Attributes
    ----------
    output_names : tuple of str
        One name per output ``y_i``: ``omega_e``, ``omega_t`` (rad/s), ``t_delta`` (ms),
        ``tau_load`` (Nm), ``u_vgt`` (%), ``afr_0 ... afr_{r-1}`` (the smoke-limit planes,
        ``t_delta - a omega_e - b omega_t`` in ms) and ``du_vgt`` (% per step, the slew).
    C, D, C_prev : ndarray, shapes (l, 3)
        ``y - y_op = C dx + D du + C_prev du_prev``; ``C_prev`` is zero except on the slew row.
    y_op : ndarray, shape (l,)
        Outputs at the operating point (absolute; ``du_vgt`` is 0 there).
    needs_u_prev : ndarray of bool, shape (l,)
        True for the outputs that need the augmented state (the slew).
    H : ndarray, shape (r, l)
        Facet normals of Y (each row selects one output with sign +1 or -1).
    h : ndarray, shape (r,)
        Offsets in deviation coordinates: ``H (y - y_op) <= h``.
    h_abs : ndarray, shape (r,)
        Offsets in absolute coordinates: ``H y <= h_abs``.
    row_names : tuple of str
        A readable description per row of ``H``.
    row_uses_u_prev : ndarray of bool, shape (r,)
        True for rows on an output with ``needs_u_prev``.
    """

    output_names: tuple[str, ...]
    C: np.ndarray
    D: np.ndarray
    C_prev: np.ndarray
    y_op: np.ndarray
    needs_u_prev: np.ndarray
    H: np.ndarray
    h: np.ndarray
    h_abs: np.ndarray
    row_names: tuple[str, ...]
    row_uses_u_prev: np.ndarray

    def augmented(self) -> tuple[np.ndarray, np.ndarray]:
        """``(C~, D~)`` for the augmented state ``x~ = [dx; du_prev]``.

        ``C~ = [C, C_prev]``, ``D~ = D``.
        """
        return np.hstack([self.C, self.C_prev]), self.D.copy()

    def without_slew(self) -> OutputConstraints:
        """The same constraints without the outputs (and rows) that need ``u_prev``."""
        keep = ~self.needs_u_prev
        rows = ~self.row_uses_u_prev
        return OutputConstraints(
            output_names=tuple(n for n, k in zip(self.output_names, keep, strict=True) if k),
            C=self.C[keep],
            D=self.D[keep],
            C_prev=self.C_prev[keep],
            y_op=self.y_op[keep],
            needs_u_prev=self.needs_u_prev[keep],
            H=self.H[np.ix_(rows, keep)],
            h=self.h[rows],
            h_abs=self.h_abs[rows],
            row_names=tuple(n for n, k in zip(self.row_names, rows, strict=True) if k),
            row_uses_u_prev=self.row_uses_u_prev[rows],
        )

    def outputs(self, dx: Any, du: Any, du_prev: Any = None) -> np.ndarray:
        """Deviation outputs ``C dx + D du (+ C_prev du_prev)`` for ``(..., 3)`` arrays."""
        dxa = np.asarray(dx, dtype=float)
        dua = np.asarray(du, dtype=float)
        if dxa.shape[-1:] != (3,) or dua.shape[-1:] != (3,):
            raise DimensionError(
                f"dx and du must have shape (..., 3), got {dxa.shape}, {dua.shape}"
            )
        y = dxa @ self.C.T + dua @ self.D.T
        if du_prev is not None:
            dpa = np.asarray(du_prev, dtype=float)
            if dpa.shape[-1:] != (3,):
                raise DimensionError(f"du_prev must have shape (..., 3), got {dpa.shape}")
            y = y + dpa @ self.C_prev.T
        return y

    def satisfied(self, dx: Any, du: Any, du_prev: Any = None, tol: float = 1e-9) -> np.ndarray:
        """Whether every row holds at deviation points.

        Rows that need ``u_prev`` are skipped when it is not given.
        """
        y = self.outputs(dx, du, du_prev)
        lhs = y @ self.H.T
        ok = lhs <= self.h + tol
        if du_prev is None:
            ok = ok | self.row_uses_u_prev
        return np.all(ok, axis=-1)


def constraints(
    reduced: ReducedModel,
    afr: AfrPolytope | None = None,
    *,
    slew: bool = True,
) -> OutputConstraints:
    """Table I of the paper and the smoke-limit polytope as one output polytope Y.

    Box rows for engine speed (1500-2500 rpm), turbo speed (50-140 krpm), ``t_delta``
    (0.35-1 ms), ``tau_load`` (0-400 Nm), ``u_vgt`` (65-85 %); one row per smoke-limit
    plane of :func:`afr_polytope`; and (``slew=True``) the VGT slew ``|u_vgt - u_prev| <= 5``
    % per step, which needs the augmented state (see :class:`OutputConstraints`).

    Parameters
    ----------
    reduced : ReducedModel
        Gives the operating point (deviation coordinates) and the limits of its genset.
    afr : AfrPolytope, optional
        The smoke-limit half-spaces; computed with the defaults of :func:`afr_polytope` when
        omitted.
    slew : bool, optional
        Include the VGT slew output.

    Returns
    -------
    OutputConstraints

    Raises
    ------
    InvalidArgumentError
        If ``reduced`` or ``afr`` has the wrong type.

    Examples
    --------
    >>> from rempc.engine import Genset, reduce, constraints
    >>> rm = reduce(Genset(), 40.0)
    >>> oc = constraints(rm)
    >>> oc.output_names[:5]
    ('omega_e', 'omega_t', 't_delta', 'tau_load', 'u_vgt')
    >>> bool(oc.satisfied(0 * rm.x_op, 0 * rm.u_op, 0 * rm.u_op))
    True
    """
    if not isinstance(reduced, ReducedModel):
        raise InvalidArgumentError(f"reduced must be a ReducedModel, got {type(reduced).__name__}")
    g = reduced.genset
    if afr is None:
        afr = afr_polytope(g)
    if not isinstance(afr, AfrPolytope):
        raise InvalidArgumentError(f"afr must be an AfrPolytope, got {type(afr).__name__}")
    lim = g.limits
    z_op = reduced.z_op
    names: list[str] = []
    Cr: list[np.ndarray] = []
    Dr: list[np.ndarray] = []
    Pr: list[np.ndarray] = []
    y0: list[float] = []
    needs: list[bool] = []
    rows: list[tuple[int, float, float, str]] = []  # (output index, sign, absolute bound, name)
    e = np.eye(3)
    z3 = np.zeros(3)

    def add(name: str, c: np.ndarray, d: np.ndarray, p: np.ndarray, yop: float, need: bool) -> int:
        names.append(name)
        Cr.append(c)
        Dr.append(d)
        Pr.append(p)
        y0.append(yop)
        needs.append(need)
        return len(names) - 1

    i = add("omega_e", e[0], z3, z3, reduced.x_op[0], False)
    rows += [
        (
            i,
            1.0,
            lim.omega_e[1],
            f"omega_e <= {lim.omega_e[1]:.4g} rad/s ({lim.omega_e[1] / RPM:.0f} rpm)",
        ),
        (
            i,
            -1.0,
            lim.omega_e[0],
            f"omega_e >= {lim.omega_e[0]:.4g} rad/s ({lim.omega_e[0] / RPM:.0f} rpm)",
        ),
    ]
    i = add("omega_t", e[1], z3, z3, reduced.x_op[1], False)
    rows += [
        (
            i,
            1.0,
            lim.omega_t[1],
            f"omega_t <= {lim.omega_t[1]:.5g} rad/s ({lim.omega_t[1] / KRPM:.0f} krpm)",
        ),
        (
            i,
            -1.0,
            lim.omega_t[0],
            f"omega_t >= {lim.omega_t[0]:.5g} rad/s ({lim.omega_t[0] / KRPM:.0f} krpm)",
        ),
    ]
    for j, (nm, unit) in enumerate((("t_delta", "ms"), ("tau_load", "Nm"), ("u_vgt", "%"))):
        i = add(nm, z3, e[j], z3, reduced.u_op[j], False)
        lo, hi = lim.u_lower[j], lim.u_upper[j]
        rows += [(i, 1.0, hi, f"{nm} <= {hi:g} {unit}"), (i, -1.0, lo, f"{nm} >= {lo:g} {unit}")]
    for k in range(afr.H.shape[0]):
        hz = afr.H[k]
        i = add(f"afr_{k}", hz[:3].copy(), hz[3:].copy(), z3, float(hz @ z_op), False)
        rows.append(
            (i, 1.0, float(afr.h[k]), f"afr_{k} <= {afr.h[k]:.6g} ms (lambda >= {lim.lambda_min})")
        )
    if slew:
        i = add("du_vgt", z3, e[2], -e[2], 0.0, True)
        rows += [
            (i, 1.0, lim.du_vgt, f"u_vgt - u_prev <= {lim.du_vgt:g} % per {lim.dt_control:g} s"),
            (i, -1.0, -lim.du_vgt, f"u_vgt - u_prev >= {-lim.du_vgt:g} % per {lim.dt_control:g} s"),
        ]
    if abs(reduced.dt - lim.dt_control) > 1e-12 and slew:
        raise InvalidArgumentError(
            f"the slew limit is per {lim.dt_control} s step but the model has dt = {reduced.dt}"
        )
    C = np.array(Cr)
    D = np.array(Dr)
    Cp = np.array(Pr)
    yop = np.array(y0)
    needs_a = np.array(needs, dtype=bool)
    H = np.zeros((len(rows), len(names)))
    h_abs = np.zeros(len(rows))
    for r, (i, sgn, bound, _) in enumerate(rows):
        H[r, i] = sgn
        h_abs[r] = sgn * bound
    h = h_abs - H @ yop
    return OutputConstraints(
        output_names=tuple(names),
        C=C,
        D=D,
        C_prev=Cp,
        y_op=yop,
        needs_u_prev=needs_a,
        H=H,
        h=h,
        h_abs=h_abs,
        row_names=tuple(r[3] for r in rows),
        row_uses_u_prev=needs_a[[r[0] for r in rows]],
    )
