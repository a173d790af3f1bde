//! Economic costs: weighted sums of squared quadratic residuals.
