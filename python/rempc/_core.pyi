"""Type stubs of the private native module ``rempc._core`` (checked by mypy.stubtest)."""

__version__: str

# ---------------------------------------------------------------- sets, tightening, feedback

# ---------------------------------------------------------------- cost and MPC solver
