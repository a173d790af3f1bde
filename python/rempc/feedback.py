"""Deprecated alias of :mod:`rempc.nilpotent`, kept for one release.

The module was renamed after what it computes, as the Rust core's ``nilpotent`` module is
named; its names are unchanged and are the same objects.

Examples
--------
>>> import rempc.feedback, rempc.nilpotent
>>> rempc.feedback.nilpotent_feedback is rempc.nilpotent.nilpotent_feedback
True
"""

from __future__ import annotations

from rempc.nilpotent import NilpotentFeedback, nilpotent_feedback

__all__ = ["NilpotentFeedback", "nilpotent_feedback"]
