//! Scenario files (TOML): the room, its objects made of parts with height bands, the robot's
//! home pose and the waypoints. The schema is documented in `scenarios/README.md`.
//!
//! Every error names the file, the key (e.g. `objects[3] (desk "desk2").size`) and the reason.

use crate::footprint::{is_convex, Geom, Shape, MAX_VERTS};
use egm_core::{EgmError, Pose2, Result};
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// One part of an object: a footprint in the object's frame with a height band.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PartSpec {
    pub name: String,
    pub shape: Shape,
    /// Pose of the part in the object's frame.
    pub offset: Pose2,
    /// Height band [z_min, z_max] (m above the floor).
    pub z_min: f64,
    pub z_max: f64,
}

/// A walking motion: the object follows a polyline at constant speed, heading along it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PathMotion {
    /// Polyline vertices in `map` (the first is where the object starts).
    pub points: Vec<[f64; 2]>,
    /// Walking speed (m/s).
    pub speed: f64,
    /// true: closed loop back to the first point; false: back and forth.
    pub looped: bool,
    /// true: the walker waits rather than step towards the robot within arm's reach, as
    /// people do; false: it walks its path blindly and pushes the robot aside.
    #[serde(default = "d_true")]
    pub yields: bool,
}

impl PathMotion {
    fn lengths(&self) -> (Vec<[f64; 2]>, f64) {
        let mut pts = self.points.clone();
        if self.looped {
            pts.push(self.points[0]);
        } else {
            pts.extend(self.points.iter().rev().skip(1));
        }
        let total: f64 = pts
            .windows(2)
            .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
            .sum();
        (pts, total)
    }

    /// The pose after walking for `t` seconds (negative: walked backwards from the start).
    pub fn pose_at(&self, t: f64) -> Pose2 {
        let (pts, total) = self.lengths();
        if pts.len() < 2 || total <= 0.0 {
            return Pose2::new(self.points[0][0], self.points[0][1], 0.0);
        }
        let mut s = (self.speed * t).rem_euclid(total);
        for w in pts.windows(2) {
            let (dx, dy) = (w[1][0] - w[0][0], w[1][1] - w[0][1]);
            let l = dx.hypot(dy);
            if l <= 0.0 {
                continue;
            }
            if s <= l {
                let f = s / l;
                return Pose2::new(w[0][0] + f * dx, w[0][1] + f * dy, dy.atan2(dx));
            }
            s -= l;
        }
        let p = pts[pts.len() - 1];
        Pose2::new(p[0], p[1], 0.0)
    }
}

/// One object of the world: named, typed, placed, made of parts.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ObjectSpec {
    pub name: String,
    /// The object type as written in the file (`desk`, `chair`, …, `wall`).
    pub kind: String,
    /// Pose of the object frame in `map` (for a walking object: its start).
    pub pose: Pose2,
    pub parts: Vec<PartSpec>,
    pub motion: Option<PathMotion>,
    /// The object appears at this simulated time (s); absent = there from the start.
    pub appear_at: Option<f64>,
}

/// A whole scenario, validated.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Scenario {
    pub name: String,
    pub description: String,
    /// Room size (m): the outer walls enclose [0, size_x] × [0, size_y].
    pub size: [f64; 2],
    pub wall_height: f64,
    pub wall_thickness: f64,
    /// Robot start pose (x, y, θ) in `map`.
    pub home: Pose2,
    /// Waypoints P0…P9 (x, y) in `map`.
    pub waypoints: Vec<[f64; 2]>,
    /// Walls (outer and inner) first, then the file's objects.
    pub objects: Vec<ObjectSpec>,
    /// Free space required around the robot at home and at each waypoint (m).
    pub clearance: f64,
}

/// The longest room side a scenario may declare (m). The world raster at the finest
/// resolution and the sensors' ray casts stay affordable inside it.
pub const MAX_ROOM_SIDE: f64 = 500.0;
/// How far outside the room (m) walls, objects and walking paths may reach.
pub const MAX_OUTSIDE: f64 = 50.0;
/// The most wall pieces and object parts a scenario may have.
pub const MAX_PARTS: usize = 200_000;
/// The largest scenario file (bytes).
pub const MAX_FILE_BYTES: u64 = 16 << 20;

/// Object types a file may use.
pub const OBJECT_TYPES: &[&str] = &[
    "desk",
    "chair",
    "sofa",
    "keyboard",
    "floor_lamp",
    "person",
    "box",
    "custom",
];

// ---- raw file layout --------------------------------------------------------------------

fn d_clearance() -> f64 {
    0.05
}
fn d_wall_h() -> f64 {
    2.5
}
fn d_wall_t() -> f64 {
    0.1
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawScenario {
    name: String,
    #[serde(default)]
    description: String,
    size: [f64; 2],
    #[serde(default = "d_wall_h")]
    wall_height: f64,
    #[serde(default = "d_wall_t")]
    wall_thickness: f64,
    #[serde(default = "d_clearance")]
    clearance: f64,
    home: [f64; 3],
    waypoints: Vec<[f64; 2]>,
    #[serde(default)]
    walls: Vec<toml::Table>,
    #[serde(default)]
    objects: Vec<toml::Table>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawWall {
    from: [f64; 2],
    to: [f64; 2],
    thickness: Option<f64>,
    height: Option<f64>,
}

fn d_desk_size() -> [f64; 2] {
    [1.4, 0.7]
}
fn d_desk_h() -> f64 {
    0.75
}
fn d_leg() -> f64 {
    0.05
}
fn d_chair_size() -> [f64; 2] {
    [0.45, 0.45]
}
fn d_seat_h() -> f64 {
    0.45
}
fn d_back_h() -> f64 {
    0.9
}
fn d_sofa_size() -> [f64; 2] {
    [2.0, 0.85]
}
fn d_sofa_h() -> f64 {
    0.85
}
fn d_kb_size() -> [f64; 2] {
    [0.45, 0.15]
}
fn d_kb_h() -> f64 {
    0.03
}
fn d_lamp_h() -> f64 {
    1.7
}
fn d_lamp_r() -> f64 {
    0.2
}
fn d_person_h() -> f64 {
    1.75
}
fn d_speed() -> f64 {
    0.6
}
fn d_true() -> bool {
    true
}
fn d_offset() -> [f64; 3] {
    [0.0, 0.0, 0.0]
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct DeskRaw {
    #[serde(rename = "type")]
    _t: String,
    name: Option<String>,
    pose: [f64; 3],
    /// [width along x, depth along y].
    #[serde(default = "d_desk_size")]
    size: [f64; 2],
    #[serde(default = "d_desk_h")]
    height: f64,
    #[serde(default = "d_leg")]
    leg: f64,
    appear_at: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ChairRaw {
    #[serde(rename = "type")]
    _t: String,
    name: Option<String>,
    pose: [f64; 3],
    #[serde(default = "d_chair_size")]
    size: [f64; 2],
    #[serde(default = "d_seat_h")]
    seat_height: f64,
    #[serde(default = "d_back_h")]
    back_height: f64,
    appear_at: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SofaRaw {
    #[serde(rename = "type")]
    _t: String,
    name: Option<String>,
    pose: [f64; 3],
    #[serde(default = "d_sofa_size")]
    size: [f64; 2],
    #[serde(default = "d_sofa_h")]
    height: f64,
    appear_at: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct KeyboardRaw {
    #[serde(rename = "type")]
    _t: String,
    name: Option<String>,
    pose: [f64; 3],
    #[serde(default = "d_kb_size")]
    size: [f64; 2],
    /// Height of the surface it lies on (a desk top).
    #[serde(default = "d_desk_h")]
    base_height: f64,
    #[serde(default = "d_kb_h")]
    thickness: f64,
    appear_at: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct LampRaw {
    #[serde(rename = "type")]
    _t: String,
    name: Option<String>,
    pose: [f64; 3],
    #[serde(default = "d_lamp_h")]
    height: f64,
    #[serde(default = "d_lamp_r")]
    head_radius: f64,
    appear_at: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PersonRaw {
    #[serde(rename = "type")]
    _t: String,
    name: Option<String>,
    /// Standing pose; optional when `path` is given (it starts at the first path point).
    pose: Option<[f64; 3]>,
    #[serde(default = "d_person_h")]
    height: f64,
    path: Option<Vec<[f64; 2]>>,
    #[serde(default = "d_speed")]
    speed: f64,
    #[serde(default = "d_true", rename = "loop")]
    looped: bool,
    #[serde(default = "d_true")]
    yields: bool,
    appear_at: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct BoxRaw {
    #[serde(rename = "type")]
    _t: String,
    name: Option<String>,
    pose: [f64; 3],
    size: [f64; 2],
    height: f64,
    #[serde(default)]
    z_min: f64,
    appear_at: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct CustomRaw {
    #[serde(rename = "type")]
    _t: String,
    name: Option<String>,
    pose: [f64; 3],
    parts: Vec<PartRaw>,
    appear_at: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PartRaw {
    name: Option<String>,
    /// "circle", "box" or "polygon".
    shape: String,
    radius: Option<f64>,
    size: Option<[f64; 2]>,
    points: Option<Vec<[f64; 2]>>,
    #[serde(default = "d_offset")]
    offset: [f64; 3],
    z: [f64; 2],
}

// ---- errors -----------------------------------------------------------------------------

fn bad(path: &Path, key: &str, reason: impl std::fmt::Display) -> EgmError {
    EgmError::BadFile {
        path: path.to_path_buf(),
        reason: format!("{key}: {reason}"),
    }
}

fn from_table<T: DeserializeOwned>(t: &toml::Table, path: &Path, key: &str) -> Result<T> {
    toml::Value::Table(t.clone())
        .try_into::<T>()
        .map_err(|e| bad(path, key, e.message().trim()))
}

fn pose3(p: [f64; 3]) -> Pose2 {
    Pose2::new(p[0], p[1], p[2])
}

fn bx(name: &str, hx: f64, hy: f64, x: f64, y: f64, z0: f64, z1: f64) -> PartSpec {
    PartSpec {
        name: name.to_string(),
        shape: Shape::Box {
            half_x: hx,
            half_y: hy,
        },
        offset: Pose2::new(x, y, 0.0),
        z_min: z0,
        z_max: z1,
    }
}

fn circ(name: &str, r: f64, x: f64, y: f64, z0: f64, z1: f64) -> PartSpec {
    PartSpec {
        name: name.to_string(),
        shape: Shape::Circle { radius: r },
        offset: Pose2::new(x, y, 0.0),
        z_min: z0,
        z_max: z1,
    }
}

fn positive(path: &Path, key: &str, v: f64) -> Result<f64> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(bad(path, key, format!("must be finite and > 0, got {v}")))
    }
}

// ---- object builders (parts in the object frame, x along the width) ------------------------

fn desk_parts(r: &DeskRaw, path: &Path, key: &str) -> Result<Vec<PartSpec>> {
    let w = positive(path, &format!("{key}.size"), r.size[0])?;
    let d = positive(path, &format!("{key}.size"), r.size[1])?;
    let h = positive(path, &format!("{key}.height"), r.height)?;
    let leg = positive(path, &format!("{key}.leg"), r.leg)?;
    let top_t = 0.03_f64.min(h / 2.0);
    if 2.0 * leg + 0.06 >= w.min(d) {
        return Err(bad(
            path,
            &format!("{key}.leg"),
            format!("legs of {leg} m do not fit under a {w}×{d} m top"),
        ));
    }
    let (lx, ly) = (w / 2.0 - 0.03 - leg / 2.0, d / 2.0 - 0.03 - leg / 2.0);
    let mut parts = vec![bx("top", w / 2.0, d / 2.0, 0.0, 0.0, h - top_t, h)];
    for (i, (sx, sy)) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
        .into_iter()
        .enumerate()
    {
        parts.push(bx(
            &format!("leg{i}"),
            leg / 2.0,
            leg / 2.0,
            sx * lx,
            sy * ly,
            0.0,
            h - top_t,
        ));
    }
    Ok(parts)
}

fn chair_parts(r: &ChairRaw, path: &Path, key: &str) -> Result<Vec<PartSpec>> {
    let w = positive(path, &format!("{key}.size"), r.size[0])?;
    let d = positive(path, &format!("{key}.size"), r.size[1])?;
    let sh = positive(path, &format!("{key}.seat_height"), r.seat_height)?;
    if r.back_height.is_nan() || r.back_height <= sh + 0.05 {
        return Err(bad(
            path,
            &format!("{key}.back_height"),
            format!("must exceed seat_height + 0.05 ({})", sh + 0.05),
        ));
    }
    let seat_t = 0.05;
    let mut parts = vec![bx("seat", w / 2.0, d / 2.0, 0.0, 0.0, sh - seat_t, sh)];
    let (lx, ly) = (w / 2.0 - 0.04, d / 2.0 - 0.04);
    for (i, (sx, sy)) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
        .into_iter()
        .enumerate()
    {
        parts.push(circ(
            &format!("leg{i}"),
            0.02,
            sx * lx,
            sy * ly,
            0.0,
            sh - seat_t,
        ));
    }
    // The back stands along the chair's rear edge (−y side).
    parts.push(bx(
        "back",
        w / 2.0,
        0.03,
        0.0,
        -d / 2.0 + 0.03,
        sh,
        r.back_height,
    ));
    Ok(parts)
}

fn sofa_parts(r: &SofaRaw, path: &Path, key: &str) -> Result<Vec<PartSpec>> {
    let w = positive(path, &format!("{key}.size"), r.size[0])?;
    let d = positive(path, &format!("{key}.size"), r.size[1])?;
    let h = positive(path, &format!("{key}.height"), r.height)?;
    let seat = 0.42_f64.min(h * 0.6);
    let arm = 0.15_f64.min(w / 6.0);
    let back = 0.2_f64.min(d / 3.0);
    Ok(vec![
        bx(
            "seat",
            w / 2.0 - arm,
            d / 2.0 - back / 2.0,
            0.0,
            back / 2.0,
            0.0,
            seat,
        ),
        bx(
            "back",
            w / 2.0,
            back / 2.0,
            0.0,
            -d / 2.0 + back / 2.0,
            0.0,
            h,
        ),
        bx(
            "arm_left",
            arm / 2.0,
            d / 2.0 - back / 2.0,
            -w / 2.0 + arm / 2.0,
            back / 2.0,
            0.0,
            seat + 0.2,
        ),
        bx(
            "arm_right",
            arm / 2.0,
            d / 2.0 - back / 2.0,
            w / 2.0 - arm / 2.0,
            back / 2.0,
            0.0,
            seat + 0.2,
        ),
    ])
}

fn person_parts(h: f64) -> Vec<PartSpec> {
    let hip = 0.49 * h;
    let shoulder = 0.82 * h;
    vec![
        circ("leg_left", 0.065, 0.0, 0.1, 0.0, hip),
        circ("leg_right", 0.065, 0.0, -0.1, 0.0, hip),
        // The torso is wider across (y) than deep (x): the person faces +x.
        PartSpec {
            name: "torso".into(),
            shape: Shape::Polygon {
                points: vec![
                    [0.12, 0.15],
                    [0.0, 0.23],
                    [-0.12, 0.15],
                    [-0.12, -0.15],
                    [0.0, -0.23],
                    [0.12, -0.15],
                ],
            },
            offset: Pose2::IDENTITY,
            z_min: hip,
            z_max: shoulder,
        },
        circ("head", 0.1, 0.0, 0.0, shoulder, h),
    ]
}

fn custom_parts(r: &CustomRaw, path: &Path, key: &str) -> Result<Vec<PartSpec>> {
    if r.parts.is_empty() {
        return Err(bad(
            path,
            &format!("{key}.parts"),
            "needs at least one part",
        ));
    }
    let mut out = Vec::new();
    for (j, p) in r.parts.iter().enumerate() {
        let pk = format!("{key}.parts[{j}]");
        let shape = match p.shape.as_str() {
            "circle" => {
                let radius = p
                    .radius
                    .ok_or_else(|| bad(path, &format!("{pk}.radius"), "missing field `radius`"))?;
                Shape::Circle {
                    radius: positive(path, &format!("{pk}.radius"), radius)?,
                }
            }
            "box" => {
                let s = p
                    .size
                    .ok_or_else(|| bad(path, &format!("{pk}.size"), "missing field `size`"))?;
                Shape::Box {
                    half_x: positive(path, &format!("{pk}.size"), s[0])? / 2.0,
                    half_y: positive(path, &format!("{pk}.size"), s[1])? / 2.0,
                }
            }
            "polygon" => {
                let pts = p
                    .points
                    .clone()
                    .ok_or_else(|| bad(path, &format!("{pk}.points"), "missing field `points`"))?;
                if pts.len() < 3 || pts.len() > MAX_VERTS || !is_convex(&pts) {
                    return Err(bad(
                        path,
                        &format!("{pk}.points"),
                        format!("must be a convex polygon of 3..={MAX_VERTS} vertices"),
                    ));
                }
                Shape::Polygon { points: pts }
            }
            other => {
                return Err(bad(
                    path,
                    &format!("{pk}.shape"),
                    format!("unknown shape {other:?} (expected circle, box or polygon)"),
                ))
            }
        };
        out.push(PartSpec {
            name: p.name.clone().unwrap_or_else(|| format!("part{j}")),
            shape,
            offset: pose3(p.offset),
            z_min: p.z[0],
            z_max: p.z[1],
        });
    }
    Ok(out)
}

// ---- loading ------------------------------------------------------------------------------

impl Scenario {
    /// Reads and validates a scenario file (robot radius 0.27 m for the free-space checks).
    pub fn from_file(path: impl AsRef<Path>) -> Result<Scenario> {
        let path = path.as_ref();
        let text = egm_core::io::read_text_limited(path, MAX_FILE_BYTES)?;
        Scenario::from_toml_str(&text, path, crate::robot::RobotConfig::default().radius)
    }

    /// Parses and validates scenario text; `path` only names the source in errors.
    pub fn from_toml_str(text: &str, path: &Path, robot_radius: f64) -> Result<Scenario> {
        let raw: RawScenario = toml::from_str(text).map_err(|e| {
            let at = e
                .span()
                .map(|s| {
                    let line = text[..s.start.min(text.len())].matches('\n').count() + 1;
                    format!(" (line {line})")
                })
                .unwrap_or_default();
            bad(path, "file", format!("{}{at}", e.message().trim()))
        })?;
        let mut sc = Scenario {
            name: raw.name.clone(),
            description: raw.description.clone(),
            size: [
                positive(path, "size", raw.size[0])?,
                positive(path, "size", raw.size[1])?,
            ],
            wall_height: positive(path, "wall_height", raw.wall_height)?,
            wall_thickness: positive(path, "wall_thickness", raw.wall_thickness)?,
            home: pose3(raw.home),
            waypoints: raw.waypoints.clone(),
            objects: Vec::new(),
            clearance: raw.clearance,
        };
        for (k, v) in sc.size.iter().enumerate() {
            if *v > MAX_ROOM_SIDE {
                return Err(bad(
                    path,
                    &format!("size[{k}]"),
                    format!("{v} m: beyond the bound of {MAX_ROOM_SIDE} m per side"),
                ));
            }
        }
        if sc.wall_thickness > MAX_OUTSIDE || sc.wall_height > MAX_OUTSIDE {
            return Err(bad(
                path,
                "wall_thickness / wall_height",
                format!("beyond the bound of {MAX_OUTSIDE} m"),
            ));
        }
        if !(sc.clearance.is_finite() && sc.clearance >= 0.0) {
            return Err(bad(
                path,
                "clearance",
                format!("must be >= 0, got {}", sc.clearance),
            ));
        }
        // Outer walls, outside the room rectangle.
        let (sx, sy, t) = (sc.size[0], sc.size[1], sc.wall_thickness);
        let outer = [
            ([-t / 2.0, -t / 2.0], [sx + t / 2.0, -t / 2.0]),
            ([sx + t / 2.0, -t / 2.0], [sx + t / 2.0, sy + t / 2.0]),
            ([sx + t / 2.0, sy + t / 2.0], [-t / 2.0, sy + t / 2.0]),
            ([-t / 2.0, sy + t / 2.0], [-t / 2.0, -t / 2.0]),
        ];
        for (i, (a, b)) in outer.into_iter().enumerate() {
            sc.objects.push(wall_object(
                &format!("outer_wall{i}"),
                a,
                b,
                t,
                sc.wall_height,
            ));
        }
        for (i, w) in raw.walls.iter().enumerate() {
            let key = format!("walls[{i}]");
            let w: RawWall = from_table(w, path, &key)?;
            let thickness = positive(path, &format!("{key}.thickness"), w.thickness.unwrap_or(t))?;
            let height = positive(
                path,
                &format!("{key}.height"),
                w.height.unwrap_or(sc.wall_height),
            )?;
            for (end, p) in [("from", w.from), ("to", w.to)] {
                sc.check_reach(path, &format!("{key}.{end}"), p[0], p[1])?;
            }
            if thickness > MAX_OUTSIDE || height > MAX_OUTSIDE {
                return Err(bad(
                    path,
                    &key,
                    format!("thickness / height beyond the bound of {MAX_OUTSIDE} m"),
                ));
            }
            if (w.to[0] - w.from[0]).hypot(w.to[1] - w.from[1]) < 1e-6 {
                return Err(bad(path, &key, "from and to are the same point"));
            }
            sc.objects.push(wall_object(
                &format!("wall{i}"),
                w.from,
                w.to,
                thickness,
                height,
            ));
        }
        for (i, t) in raw.objects.iter().enumerate() {
            let obj = parse_object(t, i, path)?;
            if sc.objects.iter().any(|o| o.name == obj.name) {
                return Err(bad(
                    path,
                    &format!("objects[{i}].name"),
                    format!("duplicate object name {:?}", obj.name),
                ));
            }
            sc.objects.push(obj);
        }
        sc.validate(path, robot_radius)?;
        Ok(sc)
    }

    /// (x, y) must be finite and within [`MAX_OUTSIDE`] of the room.
    fn check_reach(&self, path: &Path, key: &str, x: f64, y: f64) -> Result<()> {
        let inside =
            |v: f64, side: f64| v.is_finite() && v >= -MAX_OUTSIDE && v <= side + MAX_OUTSIDE;
        if inside(x, self.size[0]) && inside(y, self.size[1]) {
            return Ok(());
        }
        Err(bad(
            path,
            key,
            format!(
                "({x}, {y}) is more than {MAX_OUTSIDE} m outside the room [0, {}]×[0, {}] (or not finite)",
                self.size[0], self.size[1]
            ),
        ))
    }

    /// Checks numbers, part bands, and that home and every waypoint leave the robot free.
    pub fn validate(&self, path: &Path, robot_radius: f64) -> Result<()> {
        for (i, o) in self.objects.iter().enumerate() {
            let key = format!("objects ({} {:?})", o.kind, o.name);
            if !o.pose.is_finite() {
                return Err(bad(path, &format!("{key}.pose"), "must be finite"));
            }
            self.check_reach(path, &format!("{key}.pose"), o.pose.x, o.pose.y)?;
            if let Some(m) = &o.motion {
                for (k, q) in m.points.iter().enumerate() {
                    self.check_reach(path, &format!("{key}.path[{k}]"), q[0], q[1])?;
                }
            }
            for p in &o.parts {
                let reach = match &p.shape {
                    Shape::Box { half_x, half_y } => half_x.hypot(*half_y),
                    Shape::Circle { radius } => *radius,
                    Shape::Polygon { points } => {
                        points.iter().map(|q| q[0].hypot(q[1])).fold(0.0, f64::max)
                    }
                } + p.offset.translation_norm();
                if !(reach.is_finite() && reach <= MAX_ROOM_SIDE) {
                    return Err(bad(
                        path,
                        &format!("{key}.parts.{}", p.name),
                        format!("reaches {reach} m from the object: beyond the bound of {MAX_ROOM_SIDE} m"),
                    ));
                }
            }
            if let Some(t) = o.appear_at {
                if !(t.is_finite() && t >= 0.0) {
                    return Err(bad(
                        path,
                        &format!("{key}.appear_at"),
                        format!("must be >= 0, got {t}"),
                    ));
                }
            }
            if let Some(m) = &o.motion {
                if m.points.len() < 2 {
                    return Err(bad(
                        path,
                        &format!("{key}.path"),
                        "needs at least two points",
                    ));
                }
                if !(m.speed.is_finite() && m.speed > 0.0) {
                    return Err(bad(
                        path,
                        &format!("{key}.speed"),
                        format!("must be > 0, got {}", m.speed),
                    ));
                }
            }
            for p in &o.parts {
                let pk = format!("{key}.parts.{}", p.name);
                if !(p.z_min.is_finite()
                    && p.z_max.is_finite()
                    && p.z_min >= 0.0
                    && p.z_max > p.z_min)
                {
                    return Err(bad(
                        path,
                        &format!("{pk}.z"),
                        format!(
                            "band [{}, {}] must satisfy 0 <= z_min < z_max",
                            p.z_min, p.z_max
                        ),
                    ));
                }
                if !p.offset.is_finite() {
                    return Err(bad(path, &format!("{pk}.offset"), "must be finite"));
                }
            }
            let _ = i;
        }
        let parts: usize = self.objects.iter().map(|o| o.parts.len()).sum();
        if parts > MAX_PARTS {
            return Err(bad(
                path,
                "objects",
                format!("{parts} parts in all: beyond the bound of {MAX_PARTS}"),
            ));
        }
        let home_ok = self.home.is_finite();
        if !home_ok {
            return Err(bad(path, "home", "must be finite"));
        }
        if self.waypoints.is_empty() {
            return Err(bad(path, "waypoints", "needs at least one waypoint"));
        }
        let geoms = self.static_geoms();
        let check = |key: &str, x: f64, y: f64, margin: f64| -> Result<()> {
            if !(x.is_finite() && y.is_finite()) {
                return Err(bad(path, key, "must be finite"));
            }
            if x < robot_radius
                || y < robot_radius
                || x > self.size[0] - robot_radius
                || y > self.size[1] - robot_radius
            {
                return Err(bad(
                    path,
                    key,
                    format!(
                        "({x:.2}, {y:.2}) leaves the room [0, {}]×[0, {}] with the robot's radius",
                        self.size[0], self.size[1]
                    ),
                ));
            }
            for (g, obj, part) in &geoms {
                if g.band_overlaps(0.0, crate::robot::RobotConfig::default().height) {
                    let d = g.distance(x, y);
                    if d < robot_radius + margin {
                        return Err(bad(
                            path,
                            key,
                            format!(
                                "({x:.2}, {y:.2}) puts the robot (radius {robot_radius} m + {margin} m clearance) inside {obj}/{part} (distance {d:.3} m)"
                            ),
                        ));
                    }
                }
            }
            Ok(())
        };
        check("home", self.home.x, self.home.y, 0.0)?;
        for (i, w) in self.waypoints.iter().enumerate() {
            check(
                &format!("waypoints[{i}] (P{i})"),
                w[0],
                w[1],
                self.clearance,
            )?;
        }
        Ok(())
    }

    /// World-frame footprints of every part that does not walk, with object and part names
    /// (objects that appear later are included).
    pub fn static_geoms(&self) -> Vec<(Geom, String, String)> {
        let mut out = Vec::new();
        for o in &self.objects {
            if o.motion.is_some() {
                continue;
            }
            for p in &o.parts {
                let pose = o.pose.compose(&p.offset);
                out.push((
                    Geom::new(&p.shape, &pose, p.z_min, p.z_max),
                    o.name.clone(),
                    p.name.clone(),
                ));
            }
        }
        out
    }
}

fn wall_object(name: &str, a: [f64; 2], b: [f64; 2], thickness: f64, height: f64) -> ObjectSpec {
    // Split long walls into pieces of ≤ 1 m: tight bounds keep the sensors' early exit sharp.
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len = dx.hypot(dy);
    let yaw = dy.atan2(dx);
    let n = (len / 1.0).ceil().max(1.0) as usize;
    let piece = len / n as f64;
    let parts = (0..n)
        .map(|k| {
            let c = (k as f64 + 0.5) * piece;
            PartSpec {
                name: format!("seg{k}"),
                shape: Shape::Box {
                    half_x: piece / 2.0 + thickness / 2.0,
                    half_y: thickness / 2.0,
                },
                offset: Pose2::new(c, 0.0, 0.0),
                z_min: 0.0,
                z_max: height,
            }
        })
        .collect();
    ObjectSpec {
        name: name.to_string(),
        kind: "wall".into(),
        pose: Pose2::new(a[0], a[1], yaw),
        parts,
        motion: None,
        appear_at: None,
    }
}

fn parse_object(t: &toml::Table, i: usize, path: &Path) -> Result<ObjectSpec> {
    let kind = match t.get("type") {
        Some(toml::Value::String(s)) => s.clone(),
        Some(v) => {
            return Err(bad(
                path,
                &format!("objects[{i}].type"),
                format!("must be a string, got {v}"),
            ))
        }
        None => return Err(bad(path, &format!("objects[{i}]"), "missing field `type`")),
    };
    let given_name = t.get("name").and_then(|v| v.as_str()).map(str::to_string);
    let key = match &given_name {
        Some(n) => format!("objects[{i}] ({kind} {n:?})"),
        None => format!("objects[{i}] ({kind})"),
    };
    let default_name = format!("{kind}{i}");
    let (name, pose, parts, motion, appear_at) = match kind.as_str() {
        "desk" => {
            let r: DeskRaw = from_table(t, path, &key)?;
            let parts = desk_parts(&r, path, &key)?;
            (r.name, pose3(r.pose), parts, None, r.appear_at)
        }
        "chair" => {
            let r: ChairRaw = from_table(t, path, &key)?;
            let parts = chair_parts(&r, path, &key)?;
            (r.name, pose3(r.pose), parts, None, r.appear_at)
        }
        "sofa" => {
            let r: SofaRaw = from_table(t, path, &key)?;
            let parts = sofa_parts(&r, path, &key)?;
            (r.name, pose3(r.pose), parts, None, r.appear_at)
        }
        "keyboard" => {
            let r: KeyboardRaw = from_table(t, path, &key)?;
            let w = positive(path, &format!("{key}.size"), r.size[0])?;
            let d = positive(path, &format!("{key}.size"), r.size[1])?;
            let th = positive(path, &format!("{key}.thickness"), r.thickness)?;
            let parts = vec![bx(
                "body",
                w / 2.0,
                d / 2.0,
                0.0,
                0.0,
                r.base_height,
                r.base_height + th,
            )];
            (r.name, pose3(r.pose), parts, None, r.appear_at)
        }
        "floor_lamp" => {
            let r: LampRaw = from_table(t, path, &key)?;
            let h = positive(path, &format!("{key}.height"), r.height)?;
            let hr = positive(path, &format!("{key}.head_radius"), r.head_radius)?;
            if h < 0.5 {
                return Err(bad(
                    path,
                    &format!("{key}.height"),
                    "a floor lamp is at least 0.5 m tall",
                ));
            }
            let parts = vec![
                circ("base", 0.15, 0.0, 0.0, 0.0, 0.03),
                circ("pole", 0.015, 0.0, 0.0, 0.03, h - 0.25),
                circ("head", hr, 0.0, 0.0, h - 0.25, h),
            ];
            (r.name, pose3(r.pose), parts, None, r.appear_at)
        }
        "person" => {
            let r: PersonRaw = from_table(t, path, &key)?;
            let h = positive(path, &format!("{key}.height"), r.height)?;
            let motion = r.path.as_ref().map(|pts| PathMotion {
                points: pts.clone(),
                speed: r.speed,
                looped: r.looped,
                yields: r.yields,
            });
            let pose = match (&r.pose, &motion) {
                (Some(p), _) => pose3(*p),
                (None, Some(m)) if !m.points.is_empty() => m.pose_at(0.0),
                _ => {
                    return Err(bad(
                        path,
                        &format!("{key}.pose"),
                        "missing field `pose` (or give a `path`)",
                    ))
                }
            };
            (r.name, pose, person_parts(h), motion, r.appear_at)
        }
        "box" => {
            let r: BoxRaw = from_table(t, path, &key)?;
            let w = positive(path, &format!("{key}.size"), r.size[0])?;
            let d = positive(path, &format!("{key}.size"), r.size[1])?;
            let parts = vec![bx("body", w / 2.0, d / 2.0, 0.0, 0.0, r.z_min, r.height)];
            (r.name, pose3(r.pose), parts, None, r.appear_at)
        }
        "custom" => {
            let r: CustomRaw = from_table(t, path, &key)?;
            let parts = custom_parts(&r, path, &key)?;
            (r.name, pose3(r.pose), parts, None, r.appear_at)
        }
        other => {
            return Err(bad(
                path,
                &format!("objects[{i}].type"),
                format!(
                    "unknown object type {other:?} (expected one of {})",
                    OBJECT_TYPES.join(", ")
                ),
            ))
        }
    };
    Ok(ObjectSpec {
        name: name.unwrap_or(default_name),
        kind,
        pose,
        parts,
        motion,
        appear_at,
    })
}

/// The scenario directory shipped with the repository (for tests and benchmarks).
pub fn scenarios_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios")
}
