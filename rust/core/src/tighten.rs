//! Whole-horizon constraint tightening (paper eq. 4–5).
