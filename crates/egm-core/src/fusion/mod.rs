//! Multi-sensor fusion (issue 3): cloud → scan projection, filters, 360° merger.
