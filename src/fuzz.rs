//! A mutation fuzzer on stable Rust for every parser egm reads user files with: CARMEN
//! logs, relations, TUM and KITTI trajectories, map YAML + PGM, and scenario TOML (parsed
//! and, when valid, built into a world). cargo-fuzz needs nightly; this is the same idea
//! in a bounded loop: seeds (small valid files written here, plus the head of real files
//! when given) are mutated (bit flips, byte and token replacement with edge values,
//! insertion, deletion, duplication, splicing, truncation) and fed to the parser under
//! `catch_unwind`. A watchdog reports an input that runs longer than the hang limit.
//!
//! `cargo run --release --example fuzz_parsers -- [inputs per parser]` is the long run;
//! the unit test below is the short one.

use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// Inputs never grow beyond this (bytes).
pub const MAX_INPUT: usize = 64 << 10;
/// Separates a map input's YAML from its PGM bytes.
pub const MAP_SPLIT: &[u8] = b"\n\0--PGM--\0\n";

/// One parser under test: a name, its seeds and the call.
pub struct Target {
    pub name: &'static str,
    pub seeds: Vec<Vec<u8>>,
    pub run: fn(&[u8]) -> Outcome,
}

/// What the parser did with an input (a panic is caught by the driver, not here).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    Accepted,
    Rejected,
}

fn outcome<T, E>(r: Result<T, E>) -> Outcome {
    if r.is_ok() {
        Outcome::Accepted
    } else {
        Outcome::Rejected
    }
}

fn text(b: &[u8]) -> std::borrow::Cow<'_, str> {
    String::from_utf8_lossy(b)
}

fn run_carmen(b: &[u8]) -> Outcome {
    use egm_core::io::carmen::{parse_carmen, CarmenOptions};
    let t = text(b);
    let p = Path::new("fuzz.clf");
    let a = parse_carmen(&t, p, &CarmenOptions::default());
    #[allow(clippy::needless_update)]
    let declared = CarmenOptions {
        range_max: Some(30.0),
        ..Default::default()
    };
    let _ = parse_carmen(&t, p, &declared);
    outcome(a)
}

/// The streaming door: the raw bytes (NUL, invalid UTF-8, gzip magic and all) as a file,
/// read line by line by `read_carmen`.
fn run_carmen_file(b: &[u8]) -> Outcome {
    use egm_core::io::carmen::{read_carmen, CarmenOptions};
    let p = std::env::temp_dir().join(format!(
        "egm-fuzz-{}-{:?}.clf",
        std::process::id(),
        std::thread::current().id()
    ));
    if std::fs::write(&p, b).is_err() {
        return Outcome::Rejected;
    }
    let r = read_carmen(&p, &CarmenOptions::default());
    std::fs::remove_file(&p).ok();
    outcome(r)
}

fn run_relations(b: &[u8]) -> Outcome {
    outcome(egm_core::io::relations::parse_relations(
        &text(b),
        Path::new("fuzz.relations"),
    ))
}

fn run_tum(b: &[u8]) -> Outcome {
    let r = egm_core::io::tum::parse_tum(&text(b), Path::new("fuzz.tum"));
    if let Ok(traj) = &r {
        // The evaluator is what reads a TUM file: score it against itself.
        let rels: Vec<_> = traj
            .windows(2)
            .map(|w| egm_core::io::relations::Relation {
                t1: w[0].stamp,
                t2: w[1].stamp,
                delta: w[1].pose.relative_to(&w[0].pose),
            })
            .collect();
        let _ = egm_core::eval::relations_error(traj, &rels);
    }
    outcome(r)
}

fn run_kitti(b: &[u8]) -> Outcome {
    outcome(egm_core::io::kitti::parse_kitti(
        &text(b),
        Path::new("fuzz.kitti"),
    ))
}

fn run_map(b: &[u8]) -> Outcome {
    let (yaml, pgm) = match b.windows(MAP_SPLIT.len()).position(|w| w == MAP_SPLIT) {
        Some(k) => (&b[..k], &b[k + MAP_SPLIT.len()..]),
        None => (b, &b[..0]),
    };
    let _ = egm_core::io::map_files::parse_pgm(pgm, Path::new("fuzz.pgm"));
    outcome(egm_core::io::map_files::parse_map(
        &text(yaml),
        Path::new("fuzz.yaml"),
        |_| Ok(pgm.to_vec()),
    ))
}

fn run_scenario(b: &[u8]) -> Outcome {
    let sc = egm_sim::Scenario::from_toml_str(&text(b), Path::new("fuzz.toml"), 0.27);
    if let Ok(sc) = &sc {
        let setup = egm_sim::SensorSetup::none();
        let _ = egm_sim::World::new(sc.clone(), setup, egm_sim::WorldConfig::default(), 0);
    }
    outcome(sc)
}

fn carmen_seed() -> Vec<u8> {
    let mut s = String::from("# a CARMEN log\nPARAM robot_width 0.5\n");
    for k in 0..4 {
        let t = k as f64 * 0.2;
        s += &format!("ODOM {:.3} 0.1 0.05 0.3 0.0 0 {t} h {t}\n", 0.1 * k as f64);
        s += &format!(
            "FLASER 5 1.0 2.5 81.9 3.0 nan {0:.3} 0 0 {0:.3} 0 0 {t} h {t}\n",
            0.1 * k as f64
        );
        s += &format!(
            "ROBOTLASER1 0 -1.5708 3.1416 0.7854 30 0.01 0 5 1 2 3 4 5 0 0.1 0 0 {0:.3} 0 0 0.3 0.1 0.5 0.5 0 {t} h {t}\n",
            0.1 * k as f64
        );
    }
    s.into_bytes()
}

fn relations_seed() -> Vec<u8> {
    b"# t1 t2 x y z roll pitch yaw\n0.0 1.0 0.5 0.01 0 0 0 0.1\n1.0 2.0 0.4 -0.02 0 0 0 -0.05\n0.5 2.5 0.9 0.0 0 0 0 0.02\n"
        .to_vec()
}

fn tum_seed() -> Vec<u8> {
    let mut s = String::new();
    for k in 0..6 {
        let th = 0.1 * k as f64;
        s += &format!(
            "{:.6} {:.6} {:.6} 0 0 0 {:.9} {:.9}\n",
            k as f64 * 0.5,
            0.3 * k as f64,
            0.01 * k as f64,
            (th / 2.0).sin(),
            (th / 2.0).cos()
        );
    }
    s.into_bytes()
}

fn kitti_seed() -> Vec<u8> {
    let poses: Vec<egm_core::Pose2> = (0..4)
        .map(|k| egm_core::Pose2::new(0.5 * k as f64, -0.1 * k as f64, 0.2 * k as f64))
        .collect();
    egm_core::io::kitti::format_kitti(&poses).into_bytes()
}

fn map_seeds() -> Vec<Vec<u8>> {
    let yaml = b"image: fuzz.pgm\nmode: trinary\nresolution: 0.05\norigin: [-1.0, 2.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n";
    let mut p5 = b"P5\n# comment\n4 3\n255\n".to_vec();
    p5.extend_from_slice(&[0, 254, 205, 254, 0, 0, 254, 205, 205, 254, 254, 0]);
    let p2 = b"P2\n3 2\n255\n0 254 205\n254 0 100\n".to_vec();
    [p5, p2]
        .into_iter()
        .map(|pgm| [&yaml[..], MAP_SPLIT, &pgm[..]].concat())
        .collect()
}

fn scenario_seed() -> Vec<u8> {
    br#"name = "fuzz"
size = [6.0, 4.0]
home = [1.0, 1.0, 0.0]
waypoints = [[2.0, 2.0], [4.5, 3.0]]

[[walls]]
from = [3.0, 0.0]
to = [3.0, 1.5]

[[objects]]
type = "desk"
name = "desk1"
pose = [4.5, 1.0, 0.0]

[[objects]]
type = "person"
name = "walker"
path = [[1.0, 3.0], [5.0, 3.2]]
speed = 0.5

[[objects]]
type = "custom"
name = "thing"
pose = [1.5, 3.2, 0.3]
[[objects.parts]]
shape = "circle"
radius = 0.2
z = [0.0, 1.0]
"#
    .to_vec()
}

/// The targets with their built-in seeds, plus the first lines of the files of
/// `extra_dir` that fit a target (by extension: .clf/.log, .relations, .tum, .kitti,
/// .toml, .yaml) — e.g. the real datasets and the repository's scenarios.
fn gzipped(b: &[u8]) -> Vec<u8> {
    use std::io::Write;
    let mut gz = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
    let _ = gz.write_all(b);
    gz.finish().unwrap_or_default()
}

pub fn targets(extra: &[PathBuf]) -> Vec<Target> {
    let head = |p: &Path, lines: usize| -> Option<Vec<u8>> {
        let t = egm_core::io::read_text(p).ok()?;
        let s: Vec<&str> = t.lines().take(lines).collect();
        Some((s.join("\n") + "\n").into_bytes())
    };
    let by_ext = |exts: &[&str], lines: usize| -> Vec<Vec<u8>> {
        extra
            .iter()
            .filter(|p| {
                p.extension()
                    .and_then(|e| e.to_str())
                    .is_some_and(|e| exts.contains(&e))
            })
            .filter_map(|p| head(p, lines))
            .map(|mut v| {
                v.truncate(MAX_INPUT);
                v
            })
            .collect()
    };
    let with = |mut seeds: Vec<Vec<u8>>, more: Vec<Vec<u8>>| {
        seeds.extend(more);
        seeds
    };
    vec![
        Target {
            name: "carmen",
            seeds: with(vec![carmen_seed()], by_ext(&["clf", "log"], 12)),
            run: run_carmen,
        },
        Target {
            name: "carmen-file",
            seeds: with(
                vec![carmen_seed(), gzipped(&carmen_seed())],
                by_ext(&["clf", "log"], 12),
            ),
            run: run_carmen_file,
        },
        Target {
            name: "relations",
            seeds: with(vec![relations_seed()], by_ext(&["relations"], 20)),
            run: run_relations,
        },
        Target {
            name: "tum",
            seeds: with(vec![tum_seed()], by_ext(&["tum"], 20)),
            run: run_tum,
        },
        Target {
            name: "kitti",
            seeds: with(vec![kitti_seed()], by_ext(&["kitti"], 20)),
            run: run_kitti,
        },
        Target {
            name: "map_yaml_pgm",
            seeds: map_seeds(),
            run: run_map,
        },
        Target {
            name: "scenario_toml",
            seeds: with(vec![scenario_seed()], by_ext(&["toml"], 400)),
            run: run_scenario,
        },
    ]
}

const TOKENS: &[&str] = &[
    "0",
    "-0",
    "-1",
    "1",
    "2",
    "1e308",
    "-1e308",
    "1e-308",
    "1e-320",
    "nan",
    "NaN",
    "inf",
    "-inf",
    "+inf",
    "4294967295",
    "4294967296",
    "2147483648",
    "-2147483649",
    "18446744073709551615",
    "18446744073709551616",
    "99999999999999999999999",
    "100000",
    "100001",
    "1e9",
    "1e12",
    "0.0",
    "0x10",
    "",
    "#",
    "\"",
    "[",
    "]",
    "[]",
    "=",
    ",",
    "{",
    "}",
    "FLASER",
    "ODOM",
    "ROBOTLASER1",
    "RLASER",
    "P5",
    "P2",
    "255",
    "256",
    "65536",
    "true",
    "[[objects]]",
    "[[walls]]",
    "type = \"custom\"",
    "size = [1e9, 1e9]",
    "\u{feff}",
    "é",
];

/// Applies 1–4 random mutations to `input` (drawing splices from `pool`).
pub fn mutate(input: &[u8], pool: &[Vec<u8>], rng: &mut ChaCha8Rng) -> Vec<u8> {
    let mut v = input.to_vec();
    for _ in 0..rng.gen_range(1..=4) {
        let len = v.len();
        match rng.gen_range(0..10) {
            0 if len > 0 => {
                let i = rng.gen_range(0..len);
                v[i] ^= 1 << rng.gen_range(0..8);
            }
            1 if len > 0 => {
                let i = rng.gen_range(0..len);
                v[i] = rng.gen();
            }
            2 => {
                let i = rng.gen_range(0..=len);
                let b = *[
                    b' ', b'\n', b'\t', b'\r', b'-', b'.', b'e', b'0', b'9', 0u8, 0xff,
                ]
                .choose(rng)
                .unwrap_or(&b' ');
                v.insert(i, b);
            }
            3 if len > 0 => {
                let a = rng.gen_range(0..len);
                let b = (a + rng.gen_range(1..=64)).min(len);
                v.drain(a..b);
            }
            4 if len > 0 => {
                let a = rng.gen_range(0..len);
                let b = (a + rng.gen_range(1..=256)).min(len);
                let chunk = v[a..b].to_vec();
                let at = rng.gen_range(0..=v.len());
                for _ in 0..rng.gen_range(1..=8) {
                    v.splice(at..at, chunk.iter().copied());
                }
            }
            5 | 6 => {
                // Replace a whitespace-delimited token by an edge value.
                let starts: Vec<usize> = (0..len)
                    .filter(|&i| {
                        !v[i].is_ascii_whitespace() && (i == 0 || v[i - 1].is_ascii_whitespace())
                    })
                    .collect();
                if let Some(&a) = starts.choose(rng) {
                    let b = (a..len)
                        .find(|&i| v[i].is_ascii_whitespace())
                        .unwrap_or(len);
                    let t = TOKENS.choose(rng).unwrap_or(&"0");
                    v.splice(a..b, t.bytes());
                }
            }
            7 if len > 0 => {
                v.truncate(rng.gen_range(0..len));
            }
            8 => {
                if let Some(other) = pool.choose(rng) {
                    if !other.is_empty() {
                        let a = rng.gen_range(0..other.len());
                        let b = (a + rng.gen_range(1..=512)).min(other.len());
                        let at = rng.gen_range(0..=v.len());
                        v.splice(at..at, other[a..b].iter().copied());
                    }
                }
            }
            _ => {
                // Repeat one line many times (long logs, huge tables).
                let lines: Vec<usize> = std::iter::once(0)
                    .chain((0..len).filter(|&i| v[i] == b'\n').map(|i| i + 1))
                    .filter(|&i| i < len)
                    .collect();
                if let Some(&a) = lines.choose(rng) {
                    let b = (a..len).find(|&i| v[i] == b'\n').map_or(len, |i| i + 1);
                    let line = v[a..b].to_vec();
                    for _ in 0..rng.gen_range(1..=50) {
                        v.splice(b..b, line.iter().copied());
                    }
                }
            }
        }
        v.truncate(MAX_INPUT);
    }
    v
}

/// What a run over one target found.
#[derive(Debug, Default, Clone)]
pub struct Report {
    pub inputs: u64,
    pub accepted: u64,
    pub rejected: u64,
    pub panics: u64,
    /// The slowest input (s).
    pub slowest_s: f64,
    /// Messages of the first few panics, and where their inputs were saved.
    pub findings: Vec<String>,
}

/// Fuzzes `target` with `n` inputs from `seed`; inputs that panic are saved to
/// `findings_dir` (if given). An input running longer than `hang` makes the watchdog
/// print it (saved as `hang-<target>.bin`) and exit the process with status 3.
pub fn fuzz(
    target: &Target,
    n: u64,
    seed: u64,
    hang: Duration,
    findings_dir: Option<&Path>,
) -> Report {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut rep = Report::default();
    let current = Arc::new(Mutex::new(Vec::<u8>::new()));
    let started = Arc::new(AtomicU64::new(0));
    let done = Arc::new(AtomicBool::new(false));
    let t0 = Instant::now();
    let watchdog = {
        let (current, started, done) = (current.clone(), started.clone(), done.clone());
        let name = target.name;
        let dir = findings_dir.map(Path::to_path_buf);
        std::thread::spawn(move || {
            while !done.load(Ordering::Relaxed) {
                std::thread::sleep(Duration::from_millis(50));
                let s = started.load(Ordering::Relaxed);
                if s == 0 {
                    continue;
                }
                let now = t0.elapsed().as_nanos() as u64;
                if now.saturating_sub(s) > hang.as_nanos() as u64 {
                    let input = current.lock().map(|c| c.clone()).unwrap_or_default();
                    if let Some(d) = &dir {
                        let _ = std::fs::create_dir_all(d);
                        let _ = std::fs::write(d.join(format!("hang-{name}.bin")), &input);
                    }
                    eprintln!(
                        "HANG: {name} ran more than {hang:?} on an input of {} bytes",
                        input.len()
                    );
                    std::process::exit(3);
                }
            }
        })
    };
    let mut corpus: Vec<Vec<u8>> = target.seeds.clone();
    for i in 0..n {
        // Mostly mutate a seed; sometimes mutate an earlier accepted input further.
        let base = corpus.choose(&mut rng).cloned().unwrap_or_default();
        let input = if i < target.seeds.len() as u64 {
            target.seeds[i as usize].clone()
        } else {
            mutate(&base, &target.seeds, &mut rng)
        };
        if let Ok(mut c) = current.lock() {
            c.clone_from(&input);
        }
        let t = Instant::now();
        started.store(t0.elapsed().as_nanos().max(1) as u64, Ordering::Relaxed);
        let r = std::panic::catch_unwind(|| (target.run)(&input));
        started.store(0, Ordering::Relaxed);
        rep.slowest_s = rep.slowest_s.max(t.elapsed().as_secs_f64());
        rep.inputs += 1;
        match r {
            Ok(Outcome::Accepted) => {
                rep.accepted += 1;
                if corpus.len() < 256 && rng.gen_bool(0.05) {
                    corpus.push(input);
                }
            }
            Ok(Outcome::Rejected) => rep.rejected += 1,
            Err(payload) => {
                rep.panics += 1;
                if rep.findings.len() < 10 {
                    let msg = payload
                        .downcast_ref::<&str>()
                        .map(|s| s.to_string())
                        .or_else(|| payload.downcast_ref::<String>().cloned())
                        .unwrap_or_default();
                    let mut note = format!("panic: {msg}");
                    if let Some(d) = findings_dir {
                        let f = d.join(format!("panic-{}-{i}.bin", target.name));
                        if std::fs::create_dir_all(d).is_ok() && std::fs::write(&f, &input).is_ok()
                        {
                            note += &format!(" (input: {})", f.display());
                        }
                    }
                    rep.findings.push(note);
                }
            }
        }
    }
    done.store(true, Ordering::Relaxed);
    let _ = watchdog.join();
    rep
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The short run: every parser, 1500 mutated inputs each, no panic, no hang.
    #[test]
    fn every_parser_survives_a_short_mutation_run() {
        let repo = Path::new(env!("CARGO_MANIFEST_DIR"));
        let extra: Vec<PathBuf> = ["simple", "moderate"]
            .iter()
            .map(|s| repo.join("scenarios").join(format!("{s}.toml")))
            .collect();
        let prev = std::panic::take_hook();
        std::panic::set_hook(Box::new(|_| {}));
        let mut all = Vec::new();
        for t in targets(&extra) {
            let r = fuzz(&t, 1500, 7, Duration::from_secs(20), None);
            all.push((t.name, r));
        }
        std::panic::set_hook(prev);
        for (name, r) in &all {
            assert_eq!(r.panics, 0, "{name}: {:?}", r.findings);
            assert!(r.rejected > 0, "{name}: mutations never rejected?");
            assert!(r.accepted > 0, "{name}: even the seeds were rejected");
        }
    }

    #[test]
    fn mutations_change_inputs_and_stay_bounded() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let seed = tum_seed();
        let mut changed = 0;
        for _ in 0..200 {
            let m = mutate(&seed, std::slice::from_ref(&seed), &mut rng);
            assert!(m.len() <= MAX_INPUT);
            changed += (m != seed) as usize;
        }
        assert!(changed > 150, "{changed}");
    }
}
