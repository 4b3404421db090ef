//! The simulated world (see issue 4). Filled in by the simulator work.
