//! The MPC horizon problem: built once, updated and solved each step (Gauss–Newton SQP, clarabel).
