//! Bad scenario files fail with the file, the key and the reason.

use egm_sim::Scenario;
use std::path::Path;

const GOOD: &str = r#"
name = "t"
size = [8.0, 6.0]
home = [1.0, 1.0, 0.0]
waypoints = [[6.0, 4.0], [2.0, 4.0]]

[[objects]]
type = "desk"
name = "d1"
pose = [4.0, 3.0, 0.0]
"#;

fn err(text: &str) -> String {
    match Scenario::from_toml_str(text, Path::new("scen/bad.toml"), 0.27) {
        Ok(_) => panic!("accepted a bad file:\n{text}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn good_file_loads() {
    let sc = Scenario::from_toml_str(GOOD, Path::new("good.toml"), 0.27).expect("good");
    assert_eq!(sc.waypoints.len(), 2);
    assert!(sc
        .objects
        .iter()
        .any(|o| o.name == "d1" && o.parts.len() == 5));
}

#[test]
fn unknown_object_type() {
    let e = err(&GOOD.replace("type = \"desk\"", "type = \"tabel\""));
    assert!(e.starts_with("scen/bad.toml: objects[0].type"), "{e}");
    assert!(e.contains("unknown object type \"tabel\""), "{e}");
}

#[test]
fn missing_field() {
    let e = err(&GOOD.replace("pose = [4.0, 3.0, 0.0]", ""));
    assert!(
        e.contains("scen/bad.toml") && e.contains("objects[0] (desk \"d1\")"),
        "{e}"
    );
    assert!(e.contains("missing field `pose`"), "{e}");
    let e = err(&GOOD.replace("home = [1.0, 1.0, 0.0]", ""));
    assert!(
        e.contains("scen/bad.toml") && e.contains("missing field `home`"),
        "{e}"
    );
}

#[test]
fn unknown_key_is_named() {
    let e = err(&GOOD.replace("name = \"d1\"", "name = \"d1\"\nheigth = 0.8"));
    assert!(e.contains("objects[0]") && e.contains("heigth"), "{e}");
}

#[test]
fn start_pose_overlapping_an_obstacle() {
    let e = err(&GOOD.replace("home = [1.0, 1.0, 0.0]", "home = [4.0, 2.5, 0.0]"));
    assert!(e.starts_with("scen/bad.toml: home:"), "{e}");
    assert!(e.contains("inside d1/"), "{e}");
}

#[test]
fn waypoint_inside_an_obstacle() {
    let e = err(&GOOD.replace("[2.0, 4.0]]", "[4.5, 3.1]]"));
    assert!(e.starts_with("scen/bad.toml: waypoints[1] (P1):"), "{e}");
    assert!(e.contains("inside d1/"), "{e}");
}

#[test]
fn waypoint_outside_the_room_and_bad_band() {
    let e = err(&GOOD.replace("[6.0, 4.0]", "[9.0, 4.0]"));
    assert!(
        e.contains("waypoints[0] (P0)") && e.contains("leaves the room"),
        "{e}"
    );
    let custom = r#"
[[objects]]
type = "custom"
name = "c"
pose = [6.0, 1.0, 0.0]
parts = [{ shape = "circle", radius = 0.1, z = [1.0, 0.5] }]
"#;
    let e = err(&format!("{GOOD}{custom}"));
    assert!(e.contains("objects (custom \"c\").parts.part0.z"), "{e}");
    let e = err(&format!(
        "{GOOD}{}",
        custom.replace("\"circle\"", "\"star\"")
    ));
    assert!(
        e.contains("objects[1] (custom \"c\").parts[0].shape") && e.contains("unknown shape"),
        "{e}"
    );
}

#[test]
fn syntax_error_has_a_line() {
    let e = err("name = \"t\"\nsize = [8.0, 6.0\n");
    assert!(
        e.starts_with("scen/bad.toml: file:") && e.contains("line"),
        "{e}"
    );
}
