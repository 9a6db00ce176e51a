//! The layers, checked: every crate's imports go one way, and dem-core's go
//! down its written layers (docs/ARCHITECTURE.md, "Layers").
//!
//! A file's imports are its `use` trees and the `crate::` / `super::` paths
//! in its code (comments and its `#[cfg(test)] mod tests` left out), each
//! resolved to the longest module path that names a file. A module's folder
//! is one unit to the rest of the crate: its `mod.rs` (or the crate's root)
//! may call into its own children and they may use what it declares, so an
//! edge from a module to its own descendants is not counted. Any other circle
//! fails, naming its files and one import of each; so does an import in
//! dem-core from a lower layer to a higher one, naming the two files.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// dem-core's layers, lowest first: a module may import from its own layer
/// (without a circle) and from the layers below it, never from above.
const DEM_CORE_LAYERS: [(&str, &[&str]); 6] = [
    (
        "numbers, positions and errors",
        &["real", "position", "rng", "error"],
    ),
    ("physics", &["physics"]),
    ("scene", &["scene"]),
    ("model", &["model"]),
    (
        "backend and its records",
        &["wall_loads", "backend", "checkpoint", "ending"],
    ),
    (
        "fixtures for tests and tools",
        &["verify", "drum", "bench_bed"],
    ),
];

/// A module path (`["model", "guards"]`) and the file that holds it.
type Files = BTreeMap<Vec<String>, String>;
/// Each file's imports: the files it uses, with the path that named one.
type Edges = BTreeMap<String, BTreeMap<String, String>>;

/// The module path of a file under src/: `a/b.rs` and `a/b/mod.rs` are
/// `a::b`; `lib.rs` and `main.rs` the crate's root.
fn module_of(relative: &str) -> Vec<String> {
    let stem = relative.trim_end_matches(".rs");
    let mut parts: Vec<String> = stem.split('/').map(String::from).collect();
    if matches!(
        parts.last().map(String::as_str),
        Some("mod" | "lib" | "main")
    ) {
        parts.pop();
    }
    parts
}

/// The code of a file with its comments and its test module left out.
fn code_of(text: &str) -> String {
    let text = text
        .find("#[cfg(test)]\nmod tests")
        .map_or(text, |k| &text[..k]);
    text.lines()
        .map(|l| l.find("//").map_or(l, |k| &l[..k]))
        .collect::<Vec<_>>()
        .join("\n")
}

/// The paths of one `use` tree (`a::{b, c::{d, e as f}}`), each as segments.
fn expand(tree: &str, prefix: &[String], out: &mut Vec<Vec<String>>) {
    let mut depth = 0;
    let mut item = String::new();
    let mut items = Vec::new();
    for ch in tree
        .chars()
        .map(|c| if c.is_whitespace() { ' ' } else { c })
    {
        match ch {
            '{' => depth += 1,
            '}' => depth -= 1,
            _ => {}
        }
        if ch == ',' && depth == 0 {
            items.push(std::mem::take(&mut item));
        } else {
            item.push(ch);
        }
    }
    items.push(item);
    for item in items.iter().map(|i| i.trim()).filter(|i| !i.is_empty()) {
        let segments = |s: &str| -> Vec<String> {
            let mut p = prefix.to_vec();
            p.extend(
                s.split("::")
                    .map(str::trim)
                    .filter(|x| !x.is_empty())
                    .map(String::from),
            );
            p
        };
        match (item.find('{'), item.rfind('}')) {
            (Some(open), Some(close)) if open < close => {
                expand(&item[open + 1..close], &segments(&item[..open]), out);
            }
            // `x as y` imports x.
            _ => out.push(segments(item.split(' ').next().unwrap_or(item))),
        }
    }
}

/// Whether `c` may be part of an identifier.
fn ident_char(c: char) -> bool {
    c.is_alphanumeric() || c == '_'
}

/// The paths a file's code names: its `use` trees, and every path that
/// starts with `crate::`, `super::` or one of its own children's names.
fn paths_in(code: &str, children: &[String]) -> Vec<Vec<String>> {
    let mut out = Vec::new();
    // A `use` item starts its line (strings that say "use ..." do not).
    let mut at = 0;
    for line in code.split_inclusive('\n') {
        let start = at;
        at += line.len();
        let item = line.trim_start();
        let item = ["pub(crate) ", "pub(super) ", "pub "]
            .iter()
            .find_map(|p| item.strip_prefix(p))
            .unwrap_or(item);
        let Some(tree) = item.strip_prefix("use ") else {
            continue;
        };
        let offset = start + line.len() - tree.len();
        let end = code[offset..].find(';').map_or(code.len(), |k| offset + k);
        expand(&code[offset..end], &[], &mut out);
    }
    let starts: Vec<String> = ["crate", "super"]
        .iter()
        .map(|s| s.to_string())
        .chain(children.iter().cloned())
        .collect();
    for start in &starts {
        let needle = format!("{start}::");
        for (k, _) in code.match_indices(&needle) {
            let before = code[..k].chars().last();
            if before.is_some_and(|c| ident_char(c) || c == ':') {
                continue;
            }
            let tail: String = code[k..]
                .chars()
                .take_while(|&c| ident_char(c) || c == ':')
                .collect();
            out.push(
                tail.split("::")
                    .filter(|x| !x.is_empty())
                    .map(String::from)
                    .collect(),
            );
        }
    }
    out
}

/// The module a path names from module `at`, or None for another crate's.
fn resolve(at: &[String], path: &[String], files: &Files) -> Option<Vec<String>> {
    let first = path.first()?.as_str();
    let mut base: Vec<String> = at.to_vec();
    let mut rest = path;
    match first {
        "crate" => {
            base.clear();
            rest = &path[1..];
        }
        "super" | "self" => {
            while let Some(s) = rest.first() {
                match s.as_str() {
                    "super" => {
                        base.pop();
                    }
                    "self" => {}
                    _ => break,
                }
                rest = &rest[1..];
            }
        }
        child => {
            let mut own = at.to_vec();
            own.push(child.to_string());
            if !files.contains_key(&own) {
                return None;
            }
        }
    }
    let full: Vec<String> = base.into_iter().chain(rest.iter().cloned()).collect();
    (0..=full.len())
        .rev()
        .map(|n| full[..n].to_vec())
        .find(|m| files.contains_key(m))
}

/// Every file's imports of other files of its crate, from (path, text) pairs.
fn edges(sources: &[(String, String)]) -> (Files, Edges) {
    let files: Files = sources
        .iter()
        .map(|(p, _)| (module_of(p), p.clone()))
        .collect();
    let mut edges = Edges::new();
    for (path, text) in sources {
        let at = module_of(path);
        let children: Vec<String> = files
            .keys()
            .filter(|m| m.len() == at.len() + 1 && m.starts_with(&at))
            .map(|m| m[at.len()].clone())
            .collect();
        let mine = edges.entry(path.clone()).or_default();
        for p in paths_in(&code_of(text), &children) {
            let Some(to) = resolve(&at, &p, &files) else {
                continue;
            };
            // Itself, or its own children: one unit (see the module's doc).
            if to.starts_with(&at) {
                continue;
            }
            mine.entry(files[&to].clone())
                .or_insert_with(|| p.join("::"));
        }
    }
    (files, edges)
}

/// The circles of a graph: its strongly connected parts of two files or more
/// (Tarjan's algorithm).
fn circles(edges: &Edges) -> Vec<Vec<String>> {
    struct Walk<'a> {
        edges: &'a Edges,
        index: BTreeMap<&'a str, usize>,
        low: BTreeMap<&'a str, usize>,
        stack: Vec<&'a str>,
        on_stack: BTreeSet<&'a str>,
        found: Vec<Vec<String>>,
    }
    fn visit<'a>(w: &mut Walk<'a>, v: &'a str) {
        let n = w.index.len();
        w.index.insert(v, n);
        w.low.insert(v, n);
        w.stack.push(v);
        w.on_stack.insert(v);
        let next: Vec<&'a str> = w
            .edges
            .get(v)
            .map_or(Vec::new(), |e| e.keys().map(String::as_str).collect());
        for u in next {
            if !w.index.contains_key(u) {
                visit(w, u);
                let l = w.low[u].min(w.low[v]);
                w.low.insert(v, l);
            } else if w.on_stack.contains(u) {
                let l = w.index[u].min(w.low[v]);
                w.low.insert(v, l);
            }
        }
        if w.low[v] == w.index[v] {
            let mut part = Vec::new();
            while let Some(u) = w.stack.pop() {
                w.on_stack.remove(u);
                part.push(u.to_string());
                if u == v {
                    break;
                }
            }
            if part.len() > 1 {
                part.sort();
                w.found.push(part);
            }
        }
    }
    let mut w = Walk {
        edges,
        index: BTreeMap::new(),
        low: BTreeMap::new(),
        stack: Vec::new(),
        on_stack: BTreeSet::new(),
        found: Vec::new(),
    };
    for v in edges.keys() {
        if !w.index.contains_key(v.as_str()) {
            visit(&mut w, v);
        }
    }
    w.found
}

/// What is wrong with one crate's imports, each as a line naming the files.
fn faults(
    crate_name: &str,
    sources: &[(String, String)],
    layers: &[(&str, &[&str])],
) -> Vec<String> {
    let (files, edges) = edges(sources);
    let mut out = Vec::new();
    for part in circles(&edges) {
        let links: Vec<String> = part
            .iter()
            .flat_map(|a| {
                edges[a]
                    .iter()
                    .filter(|(b, _)| part.contains(b))
                    .map(move |(b, via)| format!("{a} -> {b} ({via})"))
            })
            .collect();
        out.push(format!(
            "{crate_name}: a circle of {} files: {}",
            part.len(),
            links.join("; ")
        ));
    }
    if layers.is_empty() {
        return out;
    }
    let layer_of = |file: &str| -> Option<usize> {
        let top = module_of(file).first().cloned()?;
        layers
            .iter()
            .position(|(_, mods)| mods.contains(&top.as_str()))
    };
    for file in files.values() {
        if module_of(file).is_empty() {
            continue;
        }
        let Some(mine) = layer_of(file) else {
            out.push(format!("{crate_name}: {file} is in no layer: add its module to DEM_CORE_LAYERS and docs/ARCHITECTURE.md"));
            continue;
        };
        for (to, via) in &edges[file] {
            match layer_of(to) {
                None => out.push(format!(
                    "{crate_name}: {file} imports through the crate's root ({via}): name the module that defines it"
                )),
                Some(theirs) if theirs > mine => out.push(format!(
                    "{crate_name}: {file} ({}) imports upward from {to} ({}): {via}",
                    layers[mine].0, layers[theirs].0
                )),
                _ => {}
            }
        }
    }
    out
}

/// Every .rs file under `src`, as (path relative to src, text).
fn sources(src: &Path) -> Vec<(String, String)> {
    let mut out = Vec::new();
    let mut dirs = vec![src.to_path_buf()];
    while let Some(dir) = dirs.pop() {
        for entry in std::fs::read_dir(&dir).expect("a crate's source folder") {
            let path = entry.expect("a folder entry").path();
            if path.is_dir() {
                dirs.push(path);
            } else if path.extension().is_some_and(|e| e == "rs") {
                let relative = path
                    .strip_prefix(src)
                    .expect("under src")
                    .to_string_lossy()
                    .replace('\\', "/");
                out.push((
                    relative,
                    std::fs::read_to_string(&path).expect("a source file"),
                ));
            }
        }
    }
    out.sort();
    out
}

#[test]
fn every_crate_imports_one_way_and_dem_core_down_its_layers() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let mut all = Vec::new();
    for (name, layers) in [
        ("dem-core", &DEM_CORE_LAYERS[..]),
        ("dem-cpu", &[][..]),
        ("dem-gpu", &[][..]),
        ("dem-validate", &[][..]),
        ("dem-workloads", &[][..]),
    ] {
        let src = sources(&root.join(name).join("src"));
        assert!(!src.is_empty(), "{name}: its sources were not found");
        all.extend(faults(name, &src, layers));
    }
    assert!(
        all.is_empty(),
        "imports that do not go one way:\n{}",
        all.join("\n")
    );
}

fn file(path: &str, text: &str) -> (String, String) {
    (path.to_string(), text.to_string())
}

#[test]
fn the_check_finds_a_circle_and_names_its_files() {
    let src = [
        file("lib.rs", "mod a;\nmod b;\nuse a::A;\n"),
        file(
            "a.rs",
            "use crate::b::{B, other::{C as D}};\npub struct A;\n",
        ),
        file("b.rs", "pub struct B;\nfn f() { let _ = crate::a::A; }\n"),
    ];
    let found = faults("toy", &src, &[]);
    assert_eq!(found.len(), 1, "{found:?}");
    assert!(
        found[0].contains("a.rs -> b.rs") && found[0].contains("b.rs -> a.rs"),
        "{found:?}"
    );
}

#[test]
fn a_folder_and_its_children_are_one_unit_but_siblings_may_not_loop() {
    // mod.rs calls its child and the child uses what mod.rs declares: allowed.
    let unit = [
        file("lib.rs", "mod run;\n"),
        file(
            "run/mod.rs",
            "mod drive;\npub struct Plan;\npub fn go() { drive::step(); }\n",
        ),
        file("run/drive.rs", "use super::Plan;\npub fn step() {}\n"),
    ];
    assert!(faults("toy", &unit, &[]).is_empty());
    // Two children that use each other: a circle, even through `super::`.
    let looped = [
        file("lib.rs", "mod run;\n"),
        file("run/mod.rs", "mod drive;\nmod finish;\n"),
        file(
            "run/drive.rs",
            "use super::finish::end;\npub fn step() {}\n",
        ),
        file("run/finish.rs", "pub fn end() { super::drive::step() }\n"),
    ];
    let found = faults("toy", &looped, &[]);
    assert_eq!(found.len(), 1, "{found:?}");
    assert!(
        found[0].contains("run/drive.rs -> run/finish.rs"),
        "{found:?}"
    );
}

#[test]
fn the_check_finds_an_upward_import_and_one_through_the_root() {
    let layers: [(&str, &[&str]); 2] = [("low", &["real"]), ("high", &["model"])];
    let src = [
        file("lib.rs", "pub mod real;\npub mod model;\npub use model::Model;\n"),
        file("real.rs", "// use crate::model::Model; (a comment is no import)\nfn f(m: &crate::model::Model) {}\n"),
        file("model.rs", "use crate::Real;\npub struct Model;\n#[cfg(test)]\nmod tests {\n    use crate::real::*;\n}\n"),
    ];
    let found = faults("toy", &src, &layers);
    assert_eq!(found.len(), 2, "{found:?}");
    assert!(
        found
            .iter()
            .any(|f| f.contains("real.rs (low) imports upward from model.rs (high)")),
        "{found:?}"
    );
    assert!(
        found
            .iter()
            .any(|f| f.contains("model.rs imports through the crate's root")),
        "{found:?}"
    );
}
