//! The corpus of bad scenes (data/bad-scenes, one minimal edit of a real scene
//! each: syntax, types, every load check of docs/SCENES.md section 4, shapes,
//! meshes, files, hostile sizes): each is refused by `Model::load` with the
//! place, problem and fix its manifest (expected.ron) gives, and by
//! `dem-validate run` with exit code 2 and the place on stderr, never a panic.

use dem_core::Model;
use serde::Deserialize;
use std::path::{Path, PathBuf};
use std::process::Command;

#[derive(Deserialize)]
struct Expected {
    file: String,
    place: String,
    problem: String,
    fix: String,
}

fn corpus() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../data/bad-scenes")
}

fn manifest() -> Vec<Expected> {
    let text = std::fs::read_to_string(corpus().join("expected.ron")).unwrap();
    ron::from_str(&text).unwrap()
}

/// What a message must never show: the contents of the files the corpus names
/// (a system file, text passed off as a shape).
const CONTENTS: &[&str] = &["root:", "not a shape", "not an stl"];

#[test]
fn the_manifest_lists_every_bad_scene_once_and_enough_of_them() {
    let listed: Vec<String> = manifest().into_iter().map(|e| e.file).collect();
    let mut on_disk: Vec<String> = std::fs::read_dir(corpus())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".ron") && n != "expected.ron")
        .collect();
    on_disk.sort();
    assert_eq!(listed, on_disk);
    assert!(listed.len() >= 50, "{} bad scenes", listed.len());
}

#[test]
fn each_bad_scene_is_refused_at_its_place_with_its_fix() {
    let mut wrong = Vec::new();
    for e in manifest() {
        let path = corpus().join(&e.file);
        let loaded = std::panic::catch_unwind(|| Model::load(&path));
        let err = match loaded {
            Err(_) => {
                wrong.push(format!("{}: panicked", e.file));
                continue;
            }
            Ok(Ok(_)) => {
                wrong.push(format!("{}: loaded", e.file));
                continue;
            }
            Ok(Err(err)) => err,
        };
        let shown = err.to_string();
        let fine = err.file.ends_with(&e.file)
            && err.place.contains(&e.place)
            && err.problem.contains(&e.problem)
            && err.fix.contains(&e.fix)
            && !CONTENTS.iter().any(|c| shown.contains(c));
        if !fine {
            wrong.push(format!(
                "{}: expected place '{}', problem '{}', fix '{}'; got\n{shown}",
                e.file, e.place, e.problem, e.fix
            ));
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
}

#[test]
fn each_bad_scene_exits_with_code_2_and_its_place_from_the_command_line() {
    let out = std::env::temp_dir().join(format!("dem-validate-bad-scenes-{}", std::process::id()));
    let mut wrong = Vec::new();
    for e in manifest() {
        let o = Command::new(env!("CARGO_BIN_EXE_dem-validate"))
            .args(["run", &e.file, "--quiet", "--out"])
            .arg(&out)
            .current_dir(corpus())
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&o.stderr);
        let fine = o.status.code() == Some(2)
            && stderr.starts_with("error: ")
            && stderr.contains(&e.place)
            && stderr.contains("fix: ")
            && !stderr.contains("panicked")
            && !stderr.contains("RUST_BACKTRACE");
        if !fine {
            wrong.push(format!("{}: exit {:?}\n{stderr}", e.file, o.status.code()));
        }
    }
    let _ = std::fs::remove_dir_all(&out);
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
}

#[test]
fn a_folder_or_a_missing_file_given_as_the_scene_is_refused_before_it_is_read() {
    let e = Model::load(&corpus().join("files")).unwrap_err();
    assert_eq!(e.place, "the file");
    assert!(e.problem.contains("is a directory"), "{e}");
    let e = Model::load(&corpus().join("no-such-scene.ron")).unwrap_err();
    assert!(e.problem.contains("cannot be read"), "{e}");
    if Path::new("/dev/zero").exists() {
        let e = Model::load(Path::new("/dev/zero")).unwrap_err();
        assert!(e.problem.contains("not a regular file"), "{e}");
    }
}

#[test]
fn a_shape_file_outside_the_folder_loads_when_allowed() {
    // 79 names ../shapes/cube.obj: refused by default (the corpus), a model when allowed.
    let path = corpus().join("079-shape-file-outside-folder.ron");
    let options = dem_core::model::LoadOptions {
        allow_outside_paths: true,
        ..Default::default()
    };
    let model = Model::load_with(&path, &options).unwrap();
    assert!(model.has_polyhedra());
    // And a device is still refused: not a regular file.
    let path = corpus().join("081-shape-file-device.ron");
    let e = Model::load_with(&path, &options).unwrap_err();
    assert!(e.problem.contains("not a regular file"), "{e}");
}

#[test]
fn a_long_run_prints_its_estimate_and_an_endless_until_is_refused() {
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("../data/scenes/single-bounce.ron");
    let out = std::env::temp_dir().join(format!("dem-validate-long-run-{}", std::process::id()));
    let run = |until: &str| {
        Command::new(env!("CARGO_BIN_EXE_dem-validate"))
            .arg("run")
            .arg(&scene)
            .args(["--quiet", "--until", until, "--out"])
            .arg(&out)
            .output()
            .unwrap()
    };
    // 1e300 s at 1e-6 s: 1e306 steps, refused before a step is taken.
    let o = run("1e300");
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("--until: ") && stderr.contains("1.000e306 steps"),
        "{stderr}"
    );
    // 1e5 s: 1e11 steps of one bead, 3.3e4 s at 3e6 particle-steps/s: the estimate is
    // printed, and the bead, at rest after about 0.3 s, ends the run long before.
    let o = run("1e5");
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{stderr}");
    assert!(
        stderr.contains("this run takes 1.000e11 steps of 1 particles: about 9.3 h"),
        "{stderr}"
    );
    let _ = std::fs::remove_dir_all(&out);
}

/// A place as the corpus meets it, in the words of docs/SCENES.md's tables:
/// indices as `[i]`, material names as `('name')`, wall names as `'name'`.
fn general(place: &str) -> String {
    let mut out = String::new();
    let mut chars = place.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '[' if chars.peek().is_some_and(|d| d.is_ascii_digit()) => {
                while chars.next_if(|d| d.is_ascii_digit()).is_some() {}
                out.push_str("[i");
            }
            '\'' => {
                for d in chars.by_ref() {
                    if d == '\'' {
                        break;
                    }
                }
                out.push_str("'name'");
            }
            _ => out.push(c),
        }
    }
    let out = out
        .replace("[k]", "[i]")
        .replace("[t]", "[i]")
        .replace("line L, column C", "line ");
    match out.split_whitespace().collect::<Vec<_>>().as_slice() {
        ["particles", a, "and", b, ..] if a.parse::<u32>().is_ok() && b.parse::<u32>().is_ok() => {
            "particles i and j".into()
        }
        ["particle", a, ..] if a.parse::<u32>().is_ok() => "particle i".into(),
        _ => out,
    }
}

/// The places the rows of docs/SCENES.md section 4 name (their first column,
/// before any parenthesis; `.field` read against the row's first place).
fn documented_places() -> Vec<String> {
    let doc =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/SCENES.md"))
            .unwrap();
    let section = doc
        .split("## 4.")
        .nth(1)
        .unwrap()
        .split("## 5.")
        .next()
        .unwrap();
    let mut places = Vec::new();
    for row in section.lines().filter(|l| l.starts_with("| `")) {
        let cell = row.split('|').nth(1).unwrap();
        // A note in parentheses ends the places, but not a material's `('name')`.
        let cut = cell
            .match_indices(" (")
            .find(|(k, _)| !cell[k + 2..].starts_with('\''));
        let cell = cut.map_or(cell, |(k, _)| &cell[..k]);
        let tokens: Vec<&str> = cell.split('`').skip(1).step_by(2).collect();
        let first = tokens[0];
        for t in &tokens {
            if t.starts_with("...") {
                continue;
            }
            let full = match t.strip_prefix('.') {
                Some(rel) => {
                    let parts: Vec<&str> = first.split('.').collect();
                    let keep = parts.len() - rel.split('.').count();
                    format!("{}.{rel}", parts[..keep].join("."))
                }
                None => t.to_string(),
            };
            places.push(general(&full));
        }
    }
    places
}

#[test]
fn every_place_of_the_load_checks_has_a_bad_scene() {
    let covered: Vec<String> = manifest().iter().map(|e| general(&e.place)).collect();
    let documented = documented_places();
    assert!(documented.len() > 50, "{documented:?}");
    let missing: Vec<&String> = documented
        .iter()
        .filter(|d| {
            !covered
                .iter()
                .any(|c| c == *d || c.starts_with(&format!("{d}[")))
        })
        .collect();
    assert!(missing.is_empty(), "no bad scene for {missing:?}");
}
