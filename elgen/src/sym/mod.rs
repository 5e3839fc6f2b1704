//! Symbolic expression graph (filled by the sym layer).
