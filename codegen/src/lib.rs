//! Symbolic engine.
