"""Whole-horizon constraint tightening (docs/method.md §2, the paper's eq. 4–5).

``Y_0 = Y``, ``Y_{j+1} = Y_j ⊖ (C L_j + D M_j) W`` and ``Y^s = Y_N ⊖ B_eps``. Every stage
keeps the normals of ``Y``; only the offsets shrink, by one support-function value of ``W``
per facet and stage, so the whole horizon is one native call (:func:`tighten`), returning a
:class:`Tightening` with the ``(N + 1, n_facets)`` offsets.

Examples
--------
>>> import numpy as np, rempc
>>> A, B = np.array([[0.5]]), np.array([[1.0]])
>>> F = rempc.nilpotent_feedback(A, B)           # K = -0.5: one step
>>> Y = rempc.Polytope.box([-1.0, -1.0], [1.0, 1.0])
>>> C, D = np.array([[1.0], [0.0]]), np.array([[0.0], [1.0]])
>>> T = rempc.tighten(Y, rempc.Zonotope.box([-0.1], [0.1]), C, D, F, N=3, eps=0.01)
>>> T.offsets
array([[1.  , 1.  , 1.  , 1.  ],
       [0.9 , 0.95, 0.9 , 0.95],
       [0.9 , 0.95, 0.9 , 0.95],
       [0.9 , 0.95, 0.9 , 0.95]])
>>> T.steady
array([0.89, 0.94, 0.89, 0.94])
"""

from __future__ import annotations

from rempc._core import Tightening, tighten

__all__ = ["Tightening", "tighten"]
