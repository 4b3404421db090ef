//! Python binding of the navigation loop, `Navigator`: one `step` per control tick takes
//! the pose, the velocity and a `FusionViews` (read in place) and returns the command.

use crate::config;
use crate::errors::to_py;
use crate::geometry::PoseArg;
use crate::nav::{behavior_name, map_of};
use crate::views::PyFusionViews;
use egm_core::planning::{NavScans, NavStatus, Navigator, NavigatorConfig};
use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

fn status_name(s: NavStatus) -> &'static str {
    match s {
        NavStatus::Idle => "idle",
        NavStatus::Moving => "moving",
        NavStatus::Blocked => "blocked",
        NavStatus::Waiting => "waiting",
        NavStatus::Recovering(_) => "recovering",
        NavStatus::GoalReached => "goal_reached",
        NavStatus::Exhausted => "exhausted",
    }
}

/// The navigator on a map (grid (H, W), resolution, origin (x, y, θ) or Pose2, as a
/// `GridMap` holds): costmap, A*, DWA, recovery and the goal policy. `config`: a dict of
/// `NavigatorConfig` fields laid over the defaults, nested for the parts
/// (`{"costmap": {...}, "planner": {...}, "dwa": {...}, "recovery": {...},
/// "replan_period": 3.0, ...}`); unknown keys are errors.
#[pyclass(module = "egm_py._egm", name = "Navigator")]
pub struct PyNavigator {
    nav: Navigator,
    behavior: Option<&'static str>,
}

#[pymethods]
impl PyNavigator {
    #[new]
    #[pyo3(signature = (grid, resolution, origin=None, config=None))]
    fn new(
        py: Python<'_>,
        grid: &Bound<'_, PyAny>,
        resolution: f64,
        origin: Option<PoseArg>,
        config: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let map = map_of(grid, resolution, origin)?;
        let cfg: NavigatorConfig = config::overlay(py, &NavigatorConfig::default(), config)?;
        let nav = py.detach(|| Navigator::new(&map, cfg)).map_err(to_py)?;
        Ok(PyNavigator {
            nav,
            behavior: None,
        })
    }

    /// Lays a saved map's low layer (grid, resolution, origin, as `new` takes the map; e.g.
    /// `map_low.yaml` beside a mission's `map.yaml`) on the costmap: lethal cells that a
    /// clear-costmap recovery, static clearing and the scans' rays keep; with static clearing
    /// on, the cameras' low band frees the cells it sees wholly as floor. Returns the number
    /// of costmap cells laid.
    #[pyo3(signature = (grid, resolution, origin=None))]
    fn set_low_layer(
        &mut self,
        grid: &Bound<'_, PyAny>,
        resolution: f64,
        origin: Option<PoseArg>,
    ) -> PyResult<usize> {
        let map = map_of(grid, resolution, origin)?;
        self.nav.set_low_layer(&map).map_err(to_py)
    }

    /// The configuration in force, as JSON.
    fn config_json(&self) -> PyResult<String> {
        serde_json::to_string_pretty(self.nav.config())
            .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))
    }

    /// A new goal (x, y) in map: forgets the path, the recovery state and the counts.
    fn set_goal(&mut self, x: f64, y: f64) -> PyResult<()> {
        self.behavior = None;
        self.nav.set_goal(x, y).map_err(to_py)
    }

    /// One control tick at `now` (s): `pose` (x, y, θ) or Pose2 in map, `velocity` (v, ω) of the
    /// base, `views` merged this tick at `pose`, `odom` the base in odom (the odometry; it
    /// keeps the cameras' near returns for DWA while they look over them, `near_field`;
    /// None = no such memory). Returns (v, ω, status) with status "idle"
    /// (no goal), "moving", "blocked", "waiting" (at an occupied goal), "recovering",
    /// "goal_reached" or "exhausted" (the last two until the next `set_goal`).
    #[pyo3(signature = (pose, velocity, views, now, odom=None))]
    fn step(
        &mut self,
        py: Python<'_>,
        pose: PoseArg,
        velocity: (f64, f64),
        views: PyRef<'_, PyFusionViews>,
        now: f64,
        odom: Option<PoseArg>,
    ) -> PyResult<(f64, f64, &'static str)> {
        let p = pose.get("pose")?;
        let o = odom.map(|o| o.get("odom")).transpose()?;
        let nav = &mut self.nav;
        let guard = views.lock()?;
        let v = guard.views();
        let cmd = py
            .detach(|| nav.step(&p, o.as_ref(), velocity, &NavScans::from_views(v), now))
            .map_err(to_py)?;
        self.behavior = match cmd.status {
            NavStatus::Recovering(b) => Some(behavior_name(b)),
            _ => None,
        };
        Ok((cmd.v, cmd.w, status_name(cmd.status)))
    }

    /// The recovery behaviour of the last step ("clear_costmap", "rotate", "back_up"), or
    /// None when it was not recovering.
    #[getter]
    fn behavior(&self) -> Option<&'static str> {
        self.behavior
    }

    /// The current goal's counts: replans, recoveries, static_freed.
    fn stats<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = self.nav.stats();
        let d = PyDict::new(py);
        d.set_item("replans", s.replans)?;
        d.set_item("recoveries", s.recoveries)?;
        d.set_item("static_freed", s.static_freed)?;
        Ok(d)
    }

    /// The near-field memory as map points, shape (N, 2): the cameras' near returns kept by
    /// odometry that DWA checks beside the scan, for the robot at `pose` (map) and `odom`
    /// (odom); cells seen at `now` are left out (they are in the scan).
    fn near_field_points<'py>(
        &self,
        py: Python<'py>,
        pose: PoseArg,
        odom: PoseArg,
        now: f64,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let pts = self
            .nav
            .near_field_points(&pose.get("pose")?, &odom.get("odom")?, now);
        let n = pts.len();
        let flat: Vec<f64> = pts.into_iter().flat_map(|(x, y)| [x, y]).collect();
        PyArray1::from_vec(py, flat).reshape([n, 2])
    }

    /// CPU time (s, of the stepping thread) per part since construction: costmap,
    /// planning, control.
    fn cpu<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let c = self.nav.cpu();
        let d = PyDict::new(py);
        d.set_item("costmap", c.costmap)?;
        d.set_item("planning", c.planning)?;
        d.set_item("control", c.control)?;
        Ok(d)
    }

    /// The path being followed, shape (N, 3) in map (N = 0 when none).
    fn path<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let p = self.nav.path();
        let flat: Vec<f64> = p.iter().flat_map(|q| [q.x, q.y, q.theta]).collect();
        PyArray1::from_vec(py, flat).reshape([p.len(), 3])
    }

    /// The costmap's costs, shape (H, W) uint8, row 0 at the bottom.
    fn costs<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<u8>>> {
        let cm = self.nav.costmap();
        PyArray1::from_vec(py, cm.costs().to_vec()).reshape([cm.height, cm.width])
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyNavigator>()?;
    Ok(())
}
