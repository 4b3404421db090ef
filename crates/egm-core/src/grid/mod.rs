//! (grid) see module docs in the files below.
