//! (slam) see module docs in the files below.
