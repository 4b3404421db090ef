//! Inline scenarios for the simulator's tests: a room's TOML header, parsing it for the
//! 0.27 m base, and a world on it with default settings.
#![allow(dead_code)]

use egm_sim::{Scenario, SensorSetup, World, WorldConfig};
use std::path::Path;

/// The robot radius the scenarios are checked against (the mission's base).
pub const ROBOT_RADIUS: f64 = 0.27;

/// The TOML of an empty room: `name`, `size` (m), `home` (x, y, θ) and one waypoint;
/// objects are appended as `[[objects]]` tables.
pub fn room_toml(name: &str, size: [f64; 2], home: [f64; 3], waypoint: [f64; 2]) -> String {
    format!("name = \"{name}\"\nsize = {size:?}\nhome = {home:?}\nwaypoints = [{waypoint:?}]\n")
}

/// A scenario from TOML text; `file` names it in errors (and resolves relative paths).
pub fn scenario(text: &str, file: &str) -> Scenario {
    Scenario::from_toml_str(text, Path::new(file), ROBOT_RADIUS).unwrap_or_else(|e| panic!("{e}"))
}

/// A world on `sc` with `setup`, default settings and `seed`.
pub fn world(sc: Scenario, setup: SensorSetup, seed: u64) -> World {
    World::new(sc, setup, WorldConfig::default(), seed).expect("world")
}
