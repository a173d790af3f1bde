//! H-polytopes and zonotopes.
