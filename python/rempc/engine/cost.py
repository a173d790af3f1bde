"""Deprecated alias of the genset's cost, kept for one release.

:func:`~rempc.engine.paper_cost` and :func:`~rempc.engine.affine_row` are imported from
:mod:`rempc.engine` itself (their module is now the private ``rempc.engine._paper_cost``), so
that ``rempc.cost`` is the one module called ``cost``: the family of economic costs.

Examples
--------
>>> from rempc.engine.cost import paper_cost
>>> import rempc.engine
>>> paper_cost is rempc.engine.paper_cost
True
"""

from __future__ import annotations

from rempc.engine._paper_cost import affine_row, paper_cost

__all__ = ["affine_row", "paper_cost"]
