//! Navigation planning: the costmap (static + obstacle + inflation layers), the global
//! planners (Dijkstra, A*), the DWA local planner and the recovery behaviours.
//!
//! A control period: `Costmap::update_obstacles` with the live scan → `path_blocked`? then
//! `GlobalPlanner::plan` again → `Dwa::step` → `Recovery::update` (which may override the
//! command) → cmd_vel. [`Navigator`] runs that period, with the goal policy, as one step.

pub mod costmap;
pub mod dwa;
pub mod global;
pub mod navigator;
pub mod near_field;
pub mod recovery;

pub use costmap::{
    Costmap, CostmapConfig, FREE_SPACE, INSCRIBED_INFLATED_OBSTACLE, LETHAL_OBSTACLE,
    MAX_NON_OBSTACLE, NO_INFORMATION,
};
pub use dwa::{Dwa, DwaCommand, DwaConfig, DwaStatus};
pub use global::{
    first_blocked, path_blocked, plan, GlobalPlanner, GlobalPlannerConfig, Plan, PlannerAlgorithm,
};
pub use navigator::{
    free_prefix, NavCommand, NavCpu, NavScans, NavStats, NavStatus, Navigator, NavigatorConfig,
};
pub use near_field::{NearField, NearFieldConfig};
pub use recovery::{Recovery, RecoveryBehavior, RecoveryConfig, RecoveryOutput};
