//! Numerical tolerances of rempc-core, in one documented settings object.
