//! Small dense linear programs with exact (polished) answers.
