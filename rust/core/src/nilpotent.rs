//! Nilpotent disturbance-feedback gains (controllers spec §2).
