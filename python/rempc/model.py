"""The controller's plant model: a discrete linear system with output constraints.

.. math::

    x_{k+1} = A x_k + B u_k + w_k, \\qquad w_k \\in W, \\qquad
    y_k = C x_k + D u_k \\in Y

(docs/method.md §1). ``x``, ``u`` and ``y`` are *model coordinates*: deviations from an
operating point. The affine offsets map them to absolute units,

.. math::

    x^{abs} = x + x_{off}, \\quad u^{abs} = u + u_{off}, \\quad
    y^{abs} = C x + D u + y_{off},

and everything a user sees — ``Y``, the economic cost, the controller's inputs, states and
outputs — is in absolute units. ``W`` acts on deviations (offsets cancel in it). The operating
point ``(x_off, u_off)`` is taken to be an equilibrium of the deviation model (no affine drift),
as it is for a linearisation at a steady state.

Slew-rate constraints (docs/method.md §6) augment the state with the previous input:
:meth:`LinearModel.augment_slew`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from rempc import _validate
from rempc.errors import DimensionError, InvalidArgumentError

__all__ = ["LinearModel"]


def _matrix(name: str, value: Any, shape: tuple[int | None, int | None]) -> np.ndarray:
    """A finite float matrix of the expected shape, else :class:`DimensionError`."""
    return _validate.matrix(name, value, shape)


def _vector(name: str, value: Any, n: int) -> np.ndarray:
    """A finite float vector of length ``n`` (None → zeros), else :class:`DimensionError`."""
    return np.zeros(n) if value is None else _validate.vector(name, value, n)


def _names(name: str, value: Sequence[str] | None, n: int, prefix: str) -> tuple[str, ...]:
    if value is None:
        return tuple(f"{prefix}{i}" for i in range(n))
    out = tuple(str(v) for v in value)
    if len(out) != n:
        raise DimensionError(f"{name}: expected {n} names, got {len(out)}")
    if len(set(out)) != n:
        raise InvalidArgumentError(f"{name}: names must be unique, got {out}")
    return out


def _as_polytope(Y: Any, l: int) -> Any:
    from rempc import Polytope

    if isinstance(Y, tuple) and len(Y) == 2:
        Y = Polytope(np.asarray(Y[0], dtype=float), np.asarray(Y[1], dtype=float))
    if not isinstance(Y, Polytope):
        raise InvalidArgumentError(
            f"Y: expected a rempc.Polytope (or an (H, h) pair), got {type(Y).__name__}"
        )
    if Y.dim != l:
        raise DimensionError(
            f"Y: expected a polytope in R^{l} (one row per output), got dimension {Y.dim}"
        )
    return Y


def _lift_disturbance(W: Any, extra: int) -> Any:
    """``W × {0}``: a disturbance set extended by ``extra`` zero coordinates (the previous-input
    block of a slew-augmented state, on which no disturbance acts)."""
    from rempc import Polytope, Zonotope

    if W is None or extra == 0:
        return W
    if isinstance(W, Zonotope):
        G = np.asarray(W.generators, dtype=float).reshape(W.dim, -1)
        return Zonotope(
            np.concatenate([np.asarray(W.center), np.zeros(extra)]),
            np.vstack([G, np.zeros((extra, G.shape[1]))]),
        )
    HW, hW = np.asarray(W.H), np.asarray(W.h)
    n = HW.shape[1]
    HWa = np.block(
        [
            [HW, np.zeros((HW.shape[0], extra))],
            [np.zeros((extra, n)), np.eye(extra)],
            [np.zeros((extra, n)), -np.eye(extra)],
        ]
    )
    return Polytope(HWa, np.concatenate([hW, np.zeros(2 * extra)]))


def _as_disturbance(W: Any, n: int) -> Any:
    """A Zonotope or Polytope of dimension n, or None for the nominal model."""
    from rempc import Polytope, Zonotope

    if W is None:
        return None
    if isinstance(W, Zonotope):
        if W.dim != n:
            raise DimensionError(f"W: expected a set in R^{n} (state dimension), got {W.dim}")
        g = np.asarray(W.generators, dtype=float)
        if not np.any(np.asarray(W.center)) and (g.size == 0 or not np.any(g)):
            return None
        return W
    if isinstance(W, Polytope):
        if W.dim != n:
            raise DimensionError(f"W: expected a set in R^{n} (state dimension), got {W.dim}")
        lo, hi = (np.asarray(v) for v in W.bounding_box())
        if not np.any(lo) and not np.any(hi):
            return None
        return W
    raise InvalidArgumentError(
        f"W: expected a rempc.Zonotope, a rempc.Polytope or None, got {type(W).__name__}"
    )


class LinearModel:
    """A discrete linear plant model with polytopic output constraints and additive disturbance.

    Parameters
    ----------
    A : array_like, shape (n, n)
    B : array_like, shape (n, m)
    C : array_like, shape (l, n)
    D : array_like, shape (l, m)
        System matrices in model (deviation) coordinates.
    Y : rempc.Polytope or (H, h)
        Output constraint set ``{y : H y <= h}`` in **absolute** output units, dimension ``l``.
    W : rempc.Zonotope, rempc.Polytope or None, optional
        Additive disturbance set on the state (dimension ``n``). ``None`` or the zero set: the
        nominal model (no tightening).
    dt : float
        Sampling time in seconds, > 0.
    x_names, u_names, y_names : sequence of str, optional
        Signal names (default ``x0, x1, ...``, ``u0 ...``, ``y0 ...``).
    x_offset, u_offset, y_offset : array_like, optional
        Affine offsets to absolute units (default zero): ``x_abs = x + x_offset``,
        ``u_abs = u + u_offset``, ``y_abs = C x + D u + y_offset``.

    Raises
    ------
    DimensionError
        A matrix or offset has the wrong shape (the message names it and the expected shape)
        or a non-finite entry.
    InvalidArgumentError
        ``Y`` / ``W`` of the wrong type, ``dt <= 0``, duplicate names.

    Examples
    --------
    >>> import numpy as np, rempc
    >>> Y = rempc.Polytope.box([-1.0, -2.0], [1.0, 2.0])
    >>> m = rempc.LinearModel([[1.0, 0.1], [0.0, 1.0]], [[0.0], [0.1]], np.eye(2),
    ...                       np.zeros((2, 1)), Y, dt=0.1)
    >>> (m.n, m.m, m.l)
    (2, 1, 2)
    >>> m.augment_slew([0], [0.5]).n
    3
    """

    def __init__(
        self,
        A: Any,
        B: Any,
        C: Any,
        D: Any,
        Y: Any,
        W: Any = None,
        dt: float = 1.0,
        *,
        x_names: Sequence[str] | None = None,
        u_names: Sequence[str] | None = None,
        y_names: Sequence[str] | None = None,
        x_offset: Any = None,
        u_offset: Any = None,
        y_offset: Any = None,
    ) -> None:
        self._A = _matrix("A", A, (None, None))
        n = self._A.shape[0]
        if self._A.shape != (n, n):
            raise DimensionError(f"A: expected a square matrix (n, n), got {self._A.shape}")
        self._B = _matrix("B", B, (n, None))
        m = self._B.shape[1]
        self._C = _matrix("C", C, (None, n))
        l = self._C.shape[0]
        self._D = _matrix("D", D, (l, m))
        if not (isinstance(dt, (int, float, np.floating)) and np.isfinite(dt) and dt > 0):
            raise InvalidArgumentError(f"dt: expected a positive finite sampling time, got {dt!r}")
        self._dt = float(dt)
        self._Y = _as_polytope(Y, l)
        self._W = _as_disturbance(W, n)
        self._x_names = _names("x_names", x_names, n, "x")
        self._u_names = _names("u_names", u_names, m, "u")
        self._y_names = _names("y_names", y_names, l, "y")
        self._x_offset = _vector("x_offset", x_offset, n)
        self._u_offset = _vector("u_offset", u_offset, m)
        self._y_offset = _vector("y_offset", y_offset, l)
        # Slew augmentation bookkeeping: the economic cost sees only the first n_physical states.
        self._n_physical = n
        for arr in (
            self._A,
            self._B,
            self._C,
            self._D,
            self._x_offset,
            self._u_offset,
            self._y_offset,
        ):
            arr.setflags(write=False)

    # ------------------------------------------------------------------ properties
    A = property(lambda self: self._A, doc="State matrix, shape (n, n).")
    B = property(lambda self: self._B, doc="Input matrix, shape (n, m).")
    C = property(lambda self: self._C, doc="Output matrix, shape (l, n).")
    D = property(lambda self: self._D, doc="Feedthrough matrix, shape (l, m).")
    Y = property(lambda self: self._Y, doc="Output constraint polytope (absolute units).")
    W = property(lambda self: self._W, doc="Disturbance set on the state, or None (nominal).")
    dt = property(lambda self: self._dt, doc="Sampling time, s.")
    x_names = property(lambda self: self._x_names, doc="State names.")
    u_names = property(lambda self: self._u_names, doc="Input names.")
    y_names = property(lambda self: self._y_names, doc="Output names.")
    x_offset = property(lambda self: self._x_offset, doc="Absolute state at model zero.")
    u_offset = property(lambda self: self._u_offset, doc="Absolute input at model zero.")
    y_offset = property(lambda self: self._y_offset, doc="Absolute output at model zero.")

    @property
    def n(self) -> int:
        """State dimension (augmented, if slew-augmented)."""
        return self._A.shape[0]

    @property
    def m(self) -> int:
        """Input dimension."""
        return self._B.shape[1]

    @property
    def l(self) -> int:
        """Output dimension."""
        return self._C.shape[0]

    @property
    def n_physical(self) -> int:
        """Number of physical states (the first ``n_physical``; the rest are ``u_prev``)."""
        return self._n_physical

    @property
    def is_nominal(self) -> bool:
        """True when ``W`` is None (no disturbance: no constraint tightening)."""
        return self._W is None

    @property
    def Y_model(self) -> Any:
        """``Y`` in model coordinates: ``{y : H y <= h - H y_offset}``."""
        from rempc import Polytope

        H = np.asarray(self._Y.H)
        return Polytope(H, np.asarray(self._Y.h) - H @ self._y_offset)

    # ------------------------------------------------------------------ coordinates
    def to_model_state(self, x_abs: Any) -> np.ndarray:
        """Absolute state → model coordinates (validated, shape (n,))."""
        return _validate.vector("x", x_abs, self.n) - self._x_offset

    def to_model_input(self, u_abs: Any) -> np.ndarray:
        """Absolute input → model coordinates (validated, shape (m,))."""
        return _validate.vector("u", u_abs, self.m) - self._u_offset

    def output(self, x_abs: Any, u_abs: Any) -> np.ndarray:
        """Absolute output ``C x + D u + y_offset`` for absolute ``x``, ``u``."""
        return (
            self._C @ self.to_model_state(x_abs)
            + self._D @ self.to_model_input(u_abs)
            + self._y_offset
        )

    def next_state(self, x_abs: Any, u_abs: Any, w: Any = None) -> np.ndarray:
        """Absolute successor state ``A x + B u + w`` (w a deviation, default 0)."""
        x = self._A @ self.to_model_state(x_abs) + self._B @ self.to_model_input(u_abs)
        if w is not None:
            x = x + _vector("w", w, self.n)
        return x + self._x_offset

    def augment_state(self, x_abs: Any, u_prev_abs: Any) -> np.ndarray:
        """Stack a physical state and the previous input into the augmented state ``[x; u_prev]``.

        Only meaningful for a slew-augmented model (``n == n_physical + m``).
        """
        if self.n != self._n_physical + self.m:
            raise InvalidArgumentError("augment_state: the model is not slew-augmented")
        return np.concatenate(
            [_vector("x", x_abs, self._n_physical), _vector("u_prev", u_prev_abs, self.m)]
        )

    def cost_selection(self) -> tuple[np.ndarray, np.ndarray]:
        """The affine map ``(S, s0)`` from model ``z = [x; u]`` to the cost's absolute
        ``[x_phys; u]``: ``z_cost = S z + s0``, S of shape (n_physical + m, n + m)."""
        n, m, npx = self.n, self.m, self._n_physical
        S = np.zeros((npx + m, n + m))
        S[:npx, :npx] = np.eye(npx)
        S[npx:, n:] = np.eye(m)
        s0 = np.concatenate([self._x_offset[:npx], self._u_offset])
        return S, s0

    # ------------------------------------------------------------------ constructors
    def replace(self, **changes: Any) -> LinearModel:
        """A copy with some constructor arguments replaced (e.g. ``W=None``)."""
        args = dict(
            A=self._A,
            B=self._B,
            C=self._C,
            D=self._D,
            Y=self._Y,
            W=self._W,
            dt=self._dt,
            x_names=self._x_names,
            u_names=self._u_names,
            y_names=self._y_names,
            x_offset=self._x_offset,
            u_offset=self._u_offset,
            y_offset=self._y_offset,
        )
        n_phys = changes.pop("_n_physical", self._n_physical)
        args.update(changes)
        out = LinearModel(**args)
        out._n_physical = n_phys
        return out

    def with_disturbance(self, W: Any) -> LinearModel:
        """A copy with the disturbance set ``W`` on the state.

        Parameters
        ----------
        W : rempc.Zonotope, rempc.Polytope or None
            A set of dimension ``n``, or, for a slew-augmented model, of dimension
            ``n_physical``: it is then extended by zeros on the previous-input block.

        Returns
        -------
        LinearModel

        Examples
        --------
        >>> import rempc
        >>> Y = rempc.Polytope.box([-1.0, -1.0], [1.0, 1.0])
        >>> m = rempc.LinearModel([[0.9]], [[0.5]], [[1.0], [0.0]], [[0.0], [1.0]], Y)
        >>> aug = m.augment_slew([0], [0.2])
        >>> aug.with_disturbance(rempc.Zonotope.box([-0.1], [0.1])).W.dim
        2
        """
        if W is not None and getattr(W, "dim", None) == self._n_physical != self.n:
            W = _lift_disturbance(W, self.n - self._n_physical)
        return self.replace(W=W)

    @classmethod
    def from_statespace(cls, sys: Any, Y: Any, W: Any = None, **kwargs: Any) -> LinearModel:
        """Build from a discrete python-control ``StateSpace``.

        Parameters
        ----------
        sys : control.StateSpace
            Discrete-time system (``sys.dt`` a positive number; ``True`` = unspecified is
            rejected because the controller needs the sampling time).
        Y, W
            As for :class:`LinearModel`.
        **kwargs
            Names and offsets, as for :class:`LinearModel`. Names default to the system's
            ``state_labels`` / ``input_labels`` / ``output_labels``.

        Raises
        ------
        InvalidArgumentError
            ``sys`` is continuous-time or has no numeric sampling time.
        """
        dt = getattr(sys, "dt", None)
        if dt is None or dt is True or isinstance(dt, bool) or not dt or dt <= 0:
            raise InvalidArgumentError(
                f"sys: expected a discrete StateSpace with a numeric dt > 0, got dt={dt!r}"
            )
        for key, attr in (
            ("x_names", "state_labels"),
            ("u_names", "input_labels"),
            ("y_names", "output_labels"),
        ):
            if key not in kwargs and getattr(sys, attr, None) is not None:
                kwargs[key] = list(getattr(sys, attr))
        return cls(
            np.asarray(sys.A),
            np.asarray(sys.B),
            np.asarray(sys.C),
            np.asarray(sys.D),
            Y,
            W,
            float(dt),
            **kwargs,
        )

    def augment_slew(self, rows: Sequence[int | str], limits: Any) -> LinearModel:
        """Add slew-rate constraints ``|u_i,k - u_i,k-1| <= limit_i`` (docs/method.md §6).

        The state is augmented with the previous input, ``x~ = [x; u_prev]``,
        ``x~+ = [A x + B u; u]``, and the rows ``Δu_i = u_i - u_prev,i`` are appended to
        ``y`` with the bounds ``[-limit_i, limit_i]`` (or ``[lo_i, hi_i]`` if ``limits`` has
        shape (k, 2)). ``W`` acts on the physical part only (``W x {0}``). The economic cost
        still sees only the physical ``x`` and ``u``.

        Parameters
        ----------
        rows : sequence of int or str
            Inputs (indices or names) whose slew is limited.
        limits : array_like, shape (k,) or (k, 2)
            Symmetric limits (> 0) or ``(lo, hi)`` pairs with ``lo < 0 < hi``, absolute units.

        Returns
        -------
        LinearModel
            A new model with ``n + m`` states and ``l + k`` outputs.

        Raises
        ------
        InvalidArgumentError
            Unknown input, a repeated row, a non-positive limit, or an already augmented model.
        """
        from rempc import Polytope

        if self.n != self._n_physical:
            raise InvalidArgumentError("augment_slew: the model is already slew-augmented")
        idx = []
        for r in rows:
            if isinstance(r, str):
                if r not in self._u_names:
                    raise InvalidArgumentError(f"rows: unknown input {r!r}")
                idx.append(self._u_names.index(r))
            else:
                i = int(r)
                if not 0 <= i < self.m:
                    raise InvalidArgumentError(
                        f"rows: input index {i} out of range 0..{self.m - 1}"
                    )
                idx.append(i)
        if len(set(idx)) != len(idx) or not idx:
            raise InvalidArgumentError(f"rows: expected distinct inputs, got {list(rows)}")
        k = len(idx)
        lim = np.asarray(limits, dtype=float)
        if lim.shape == (k,):
            lo, hi = -lim, lim
        elif lim.shape == (k, 2):
            lo, hi = lim[:, 0], lim[:, 1]
        else:
            raise DimensionError(f"limits: expected shape ({k},) or ({k}, 2), got {lim.shape}")
        if not (np.all(np.isfinite(lim)) and np.all(lo < 0) and np.all(hi > 0)):
            raise InvalidArgumentError("limits: expected finite limits with lo < 0 < hi")
        n, m, l = self.n, self.m, self.l
        A = np.block([[self._A, np.zeros((n, m))], [np.zeros((m, n + m))]])
        B = np.vstack([self._B, np.eye(m)])
        E = np.eye(m)[idx]  # (k, m) selection
        C = np.block([[self._C, np.zeros((l, m))], [np.zeros((k, n)), -E]])
        D = np.vstack([self._D, E])
        H = np.asarray(self._Y.H)
        h = np.asarray(self._Y.h)
        nf = H.shape[0]
        Hs = np.zeros((nf + 2 * k, l + k))
        Hs[:nf, :l] = H
        Hs[nf : nf + k, l:] = np.eye(k)
        Hs[nf + k :, l:] = -np.eye(k)
        Y = Polytope(Hs, np.concatenate([h, hi, -lo]))
        return self.replace(
            A=A,
            B=B,
            C=C,
            D=D,
            Y=Y,
            W=_lift_disturbance(self._W, m),
            x_names=self._x_names + tuple(f"{u}_prev" for u in self._u_names),
            y_names=self._y_names + tuple(f"d_{self._u_names[i]}" for i in idx),
            x_offset=np.concatenate([self._x_offset, self._u_offset]),
            y_offset=np.concatenate([self._y_offset, np.zeros(k)]),
            _n_physical=self._n_physical,
        )

    def __repr__(self) -> str:
        w = "nominal" if self._W is None else type(self._W).__name__
        return (
            f"LinearModel(n={self.n}, m={self.m}, l={self.l}, dt={self._dt}, "
            f"n_facets={self._Y.n_facets}, W={w})"
        )
