//! (matching) see module docs in the files below.
