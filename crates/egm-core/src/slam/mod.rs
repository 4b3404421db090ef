//! (slam)
