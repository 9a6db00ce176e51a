//! docs/GUIDE.md as a newcomer follows it: every command of the guide is run, in
//! the guide's order, in a scratch folder laid out as the guide's repository root,
//! with the binary cargo built for this test; every file the guide writes is
//! written there first; every exit code and every quoted message is checked.
//!
//! The guide's fenced blocks, by their info string (the words after the fence):
//!
//! - ```` ```sh ```` (or ```` ```console ````, whose commands start with `$ ` and whose other
//!   lines are expected output): commands, one a line, run without a shell (no pipes,
//!   no redirections), each expected to exit 0. `exit=N` expects exit code N instead (the
//!   mistakes). `interrupt=PATH` presses Ctrl-C (sends SIGINT) once PATH exists and
//!   expects exit code 130.
//! - ```` ```LANG file=PATH ````: written to PATH (relative to the scratch root).
//! - ```` ```diff file=PATH base=PATH ````: PATH is the file `base` with the block's change:
//!   lines marked `-` (and the context lines, marked ` `) are found once, together, in
//!   `base` and replaced by the lines marked `+` (and the context lines).
//! - ```` ```text output ````: what the command before it prints. Each line must be found
//!   in one line of that command's output (stdout and stderr); `...` stands for text that
//!   varies, and the parts between must appear in order.
//! - ```` ```text ````: example output with figures that vary; shown, not checked.
//!
//! Any other block (a bare fence, another language, an indented fence) fails the test,
//! so that no command can sit in the guide untested.
//!
//! Commands other than `dem-validate`: `mkdir`, `cp` and `cmp` are run as they are;
//! `pvpython` is run where ParaView is installed, and otherwise skipped (a failure where
//! CI or DEM_REQUIRE_PARAVIEW is set, as in tests/paraview.rs); the commands of
//! [`NOT_RUN`] are not run, for the reason given there. GPU commands (`--backend gpu`, and
//! `compare` of the GPU) run where there is an adapter; without one the tool must refuse
//! them with exit code 2 and say how to get one (DEM_REQUIRE_GPU makes a missing adapter
//! a failure, as in tests/cli.rs). The whole guide ran in 27 to 41 s on 2 cores beside
//! other builds, its GPU commands on Mesa's lavapipe (about 11 s of it).

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Commands the guide shows that this test does not run, and why.
const NOT_RUN: &[(&str, &str)] = &[
    (
        "cargo",
        "builds the tool: this test runs the binary that cargo built for it",
    ),
    ("paraview", "opens ParaView's window"),
];

/// Programs the guide uses that are run as they are (on every Unix).
const PLAIN: &[&str] = &["mkdir", "cp", "cmp"];

/// Files of the repository the guide's commands read, copied into the scratch root.
const REPO_FOLDERS: &[&str] = &["data/guide"];

/// The most a single command may take (a software GPU is slow).
const COMMAND_TIMEOUT: Duration = Duration::from_secs(300);

/// The exit code of a run stopped by Ctrl-C (dem-validate/src/run, INTERRUPTED_EXIT).
const INTERRUPTED: i32 = 130;

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn guide_text() -> String {
    let path = repo().join("docs/GUIDE.md");
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

#[derive(Debug, PartialEq)]
enum Block {
    /// Commands with the exit code each must give; a console block's expected output
    /// lines follow their command.
    Commands {
        line: usize,
        exit: i32,
        interrupt: Option<String>,
        commands: Vec<(Vec<String>, Vec<String>)>,
    },
    File {
        line: usize,
        path: String,
        text: String,
    },
    Diff {
        line: usize,
        path: String,
        base: String,
        text: String,
    },
    Output {
        line: usize,
        text: String,
    },
    Shown,
}

/// The fenced blocks of a Markdown text, or the first problem (with its line).
fn blocks(doc: &str) -> Result<Vec<Block>, String> {
    let mut out = Vec::new();
    let mut lines = doc.lines().enumerate();
    while let Some((k, l)) = lines.next() {
        let line = k + 1;
        if l.trim_start().starts_with("~~~") {
            return Err(format!(
                "line {line}: a ~~~ fence (this test reads ``` fences only)"
            ));
        }
        if !l.starts_with("```") {
            if l.trim_start().starts_with("```") {
                return Err(format!(
                    "line {line}: an indented fence (this test reads fences at the start of a line only)"
                ));
            }
            continue;
        }
        let info = l.trim_start_matches('`').trim();
        let mut body = Vec::new();
        loop {
            match lines.next() {
                Some((_, b)) if b.trim_end() == "```" => break,
                Some((_, b)) if b.trim_start().starts_with("```") => {
                    return Err(format!(
                        "line {line}: a fence inside the block that starts here"
                    ))
                }
                Some((_, b)) => body.push(b),
                None => return Err(format!("line {line}: the block is never closed")),
            }
        }
        out.push(block(line, info, &body)?);
    }
    Ok(out)
}

fn block(line: usize, info: &str, body: &[&str]) -> Result<Block, String> {
    let mut words = info.split_whitespace();
    let lang = words.next().unwrap_or("");
    let mut attrs = std::collections::BTreeMap::new();
    let mut flags = Vec::new();
    for w in words {
        match w.split_once('=') {
            Some((k, v)) => {
                attrs.insert(k, v.to_string());
            }
            None => flags.push(w),
        }
    }
    let text = body.iter().map(|b| format!("{b}\n")).collect::<String>();
    let unknown = |what: &str| {
        Err(format!(
            "line {line}: a block of an unknown kind (```{info}): {what}; \
             see dem-validate/tests/guide.rs for the kinds it knows"
        ))
    };
    match lang {
        "sh" | "console" => {
            if !flags.is_empty() || attrs.keys().any(|k| *k != "exit" && *k != "interrupt") {
                return unknown("a command block takes only exit=N and interrupt=PATH");
            }
            let interrupt = attrs.get("interrupt").cloned();
            let exit = match attrs.get("exit") {
                Some(n) => n
                    .parse()
                    .map_err(|_| format!("line {line}: exit={n} is not a number"))?,
                None if interrupt.is_some() => INTERRUPTED,
                None => 0,
            };
            let commands = commands(line, lang == "console", body)?;
            if commands.is_empty() {
                return Err(format!("line {line}: a command block without a command"));
            }
            if interrupt.is_some() && commands.len() != 1 {
                return Err(format!("line {line}: an interrupt block holds one command"));
            }
            Ok(Block::Commands {
                line,
                exit,
                interrupt,
                commands,
            })
        }
        "text" => match (flags.as_slice(), attrs.is_empty()) {
            ([], true) => Ok(Block::Shown),
            (["output"], true) => Ok(Block::Output { line, text }),
            _ => unknown("text takes only the word output"),
        },
        "diff" => match (
            attrs.get("file"),
            attrs.get("base"),
            attrs.len(),
            flags.len(),
        ) {
            (Some(path), Some(base), 2, 0) => Ok(Block::Diff {
                line,
                path: path.clone(),
                base: base.clone(),
                text,
            }),
            _ => unknown("a diff needs file=PATH and base=PATH"),
        },
        "" => unknown("a fence without a kind"),
        _ => match (attrs.get("file"), attrs.len(), flags.len()) {
            (Some(path), 1, 0) => Ok(Block::File {
                line,
                path: path.clone(),
                text,
            }),
            _ => unknown("a block of a language is a file to write, with file=PATH"),
        },
    }
}

/// A command as words, with the output a console block expects of it.
type Written = (Vec<String>, Vec<String>);

/// The commands of a block, each as words, with a console block's expected output.
fn commands(line: usize, console: bool, body: &[&str]) -> Result<Vec<Written>, String> {
    let mut out: Vec<Written> = Vec::new();
    let mut pending = String::new();
    for (k, raw) in body.iter().enumerate() {
        let at = line + 1 + k;
        let l = raw.trim();
        let command = if console {
            match l.strip_prefix("$ ") {
                Some(c) => c,
                None if pending.is_empty() => {
                    if !l.is_empty() {
                        match out.last_mut() {
                            Some((_, expected)) => expected.push(l.to_string()),
                            None => {
                                return Err(format!("line {at}: output before any `$ ` command"))
                            }
                        }
                    }
                    continue;
                }
                None => l,
            }
        } else {
            l
        };
        if pending.is_empty() && (command.is_empty() || command.starts_with('#')) {
            continue;
        }
        pending.push_str(command);
        if let Some(p) = pending.strip_suffix('\\') {
            pending = format!("{p} ");
            continue;
        }
        let words = words(&pending).map_err(|e| format!("line {at}: {e}"))?;
        if !words.is_empty() {
            out.push((words, Vec::new()));
        }
        pending.clear();
    }
    if !pending.is_empty() {
        return Err(format!("line {line}: a command ends in a backslash"));
    }
    Ok(out)
}

/// A command line split as a shell would split it, for what the guide writes: words,
/// 'single' and "double" quotes, and a trailing # comment. Anything that needs a shell
/// (pipes, redirections, variables, globs) is refused: these commands run without one.
fn words(line: &str) -> Result<Vec<String>, String> {
    let mut out = Vec::new();
    let mut word: Option<String> = None;
    let mut chars = line.chars();
    while let Some(c) = chars.next() {
        match c {
            c if c.is_whitespace() => {
                if let Some(w) = word.take() {
                    out.push(w);
                }
            }
            '#' if word.is_none() => break,
            '\'' | '"' => {
                let w = word.get_or_insert_with(String::new);
                loop {
                    match chars.next() {
                        Some(q) if q == c => break,
                        Some(x) => w.push(x),
                        None => return Err(format!("an unclosed {c} in `{line}`")),
                    }
                }
            }
            '|' | '>' | '<' | '&' | ';' | '$' | '`' | '*' | '?' | '(' | ')' | '~' => {
                return Err(format!(
                    "`{line}` needs a shell ({c}): the guide's commands run without one"
                ))
            }
            c => word.get_or_insert_with(String::new).push(c),
        }
    }
    out.extend(word);
    Ok(out)
}

/// `base` with a diff block's change applied.
fn patched(base: &str, diff: &str) -> Result<String, String> {
    let (mut old, mut new) = (Vec::new(), Vec::new());
    for l in diff.lines() {
        match l.chars().next() {
            Some('-') => old.push(&l[1..]),
            Some('+') => new.push(&l[1..]),
            Some(' ') => {
                old.push(&l[1..]);
                new.push(&l[1..]);
            }
            None => {
                old.push("");
                new.push("");
            }
            Some(_) => {
                return Err(format!(
                    "a diff line starts with neither -, + nor a space: `{l}`"
                ))
            }
        }
    }
    let lines: Vec<&str> = base.lines().collect();
    let at: Vec<usize> = (0..lines.len().saturating_sub(old.len()) + 1)
        .filter(|&i| lines[i..].starts_with(&old))
        .collect();
    if old.is_empty() || at.len() != 1 {
        return Err(format!(
            "the lines marked - are found {} times in the base, not once:\n{}",
            at.len(),
            old.join("\n")
        ));
    }
    let i = at[0];
    let mut out: Vec<&str> = lines[..i].to_vec();
    out.extend(&new);
    out.extend(&lines[i + old.len()..]);
    Ok(out.iter().map(|l| format!("{l}\n")).collect())
}

/// The line of `expected` (with `...` for what varies) found in `output`, or not.
fn appears(expected: &str, output: &str) -> bool {
    let parts: Vec<&str> = expected
        .split("...")
        .map(str::trim)
        .filter(|p| !p.is_empty())
        .collect();
    output.lines().any(|l| {
        let mut rest = l;
        parts.iter().all(|p| match rest.find(p) {
            Some(i) => {
                rest = &rest[i + p.len()..];
                true
            }
            None => false,
        })
    })
}

/// Whether pvpython is here; when not, whether that fails the test.
fn paraview() -> bool {
    let here = Command::new("pvpython")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    if !here
        && (std::env::var_os("CI").is_some() || std::env::var_os("DEM_REQUIRE_PARAVIEW").is_some())
    {
        panic!("pvpython missing: apt-get install -y paraview python3-paraview");
    }
    here
}

/// What a command printed and how it ended.
struct Ran {
    code: Option<i32>,
    output: String,
}

fn run(root: &Path, logs: &Path, n: usize, words: &[String], interrupt: Option<&str>) -> Ran {
    let program = if words[0] == "dem-validate" {
        PathBuf::from(env!("CARGO_BIN_EXE_dem-validate"))
    } else {
        PathBuf::from(&words[0])
    };
    let (out_path, err_path) = (logs.join(format!("{n}.out")), logs.join(format!("{n}.err")));
    let mut child = Command::new(&program)
        .args(&words[1..])
        .current_dir(root)
        .env_remove("DEM_ALLOW_OUTSIDE_PATHS")
        .stdin(Stdio::null())
        .stdout(std::fs::File::create(&out_path).unwrap())
        .stderr(std::fs::File::create(&err_path).unwrap())
        .spawn()
        .unwrap_or_else(|e| panic!("{}: {e}", program.display()));
    let t0 = Instant::now();
    let mut pressed = interrupt.is_none();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if !pressed && root.join(interrupt.unwrap()).exists() {
            // Ctrl-C: SIGINT to the run, as the terminal sends it.
            let sent = Command::new("kill")
                .args(["-INT", &child.id().to_string()])
                .status()
                .unwrap();
            assert!(sent.success(), "kill -INT failed");
            pressed = true;
        }
        if t0.elapsed() > COMMAND_TIMEOUT {
            let _ = child.kill();
            let _ = child.wait();
            panic!("`{}` ran longer than {COMMAND_TIMEOUT:?}", words.join(" "));
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    let output = format!(
        "{}{}",
        std::fs::read_to_string(&out_path).unwrap_or_default(),
        std::fs::read_to_string(&err_path).unwrap_or_default()
    );
    assert!(
        pressed,
        "`{}` ended before {} appeared, so Ctrl-C could not be pressed:\n{output}",
        words.join(" "),
        interrupt.unwrap_or_default()
    );
    Ran {
        code: status.code(),
        output,
    }
}

/// Whether a dem-validate command needs a GPU adapter.
fn needs_gpu(words: &[String]) -> bool {
    let has = |a: &str, b: &str| words.windows(2).any(|w| w[0] == a && w[1] == b);
    match words.get(1).map(String::as_str) {
        Some("run") => has("--backend", "gpu"),
        Some("compare") => !has("--candidate", "cpu-f32"),
        _ => false,
    }
}

fn scratch() -> (PathBuf, PathBuf) {
    let dir = std::env::temp_dir().join(format!("dem-guide-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let (root, logs) = (dir.join("root"), dir.join("logs"));
    std::fs::create_dir_all(&root).unwrap();
    std::fs::create_dir_all(&logs).unwrap();
    for folder in REPO_FOLDERS {
        let to = root.join(folder);
        std::fs::create_dir_all(&to).unwrap();
        for f in std::fs::read_dir(repo().join(folder)).unwrap().flatten() {
            if f.path().is_file() {
                std::fs::copy(f.path(), to.join(f.file_name())).unwrap();
            }
        }
    }
    (root, logs)
}

fn write(root: &Path, path: &str, text: &str) {
    let p = root.join(path);
    std::fs::create_dir_all(p.parent().unwrap()).unwrap();
    std::fs::write(&p, text).unwrap();
}

#[test]
fn the_guide_has_no_block_of_an_unknown_kind() {
    let blocks = blocks(&guide_text()).unwrap_or_else(|e| panic!("docs/GUIDE.md: {e}"));
    let commands = blocks
        .iter()
        .filter(|b| matches!(b, Block::Commands { .. }))
        .count();
    assert!(
        commands >= 20,
        "only {commands} command blocks in the guide"
    );
    // Every quoted output follows a command.
    let mut after_command = false;
    for b in &blocks {
        match b {
            Block::Output { line, .. } => {
                assert!(
                    after_command,
                    "docs/GUIDE.md line {line}: output with no command before it"
                )
            }
            Block::Commands { .. } => after_command = true,
            _ => {}
        }
    }
}

#[test]
fn the_reader_of_the_guide_refuses_what_it_cannot_test() {
    let refused = |doc: &str, needle: &str| {
        let e = blocks(doc).expect_err(doc);
        assert!(e.contains(needle), "{doc}: {e}");
    };
    refused("```\nls\n```\n", "unknown kind");
    refused("```bash\ndem-validate run\n```\n", "unknown kind");
    refused("```ron\nScene()\n```\n", "unknown kind");
    refused("```sh quick\ndem-validate run\n```\n", "unknown kind");
    refused("```text input\nx\n```\n", "unknown kind");
    refused("- a list\n  ```sh\n  dem-validate run\n  ```\n", "indented");
    refused("```sh\ndem-validate run | tee log\n```\n", "needs a shell");
    refused("```sh\n# nothing\n```\n", "without a command");
    refused("```sh\ndem-validate run\n", "never closed");
    refused("~~~sh\ndem-validate run\n~~~\n", "~~~ fence");
    let b = blocks(
        "text\n```console\n$ dem-validate run 'a b' \\\n  --until 0.1  # short\nstatus  done\n```\n\
         ```sh exit=2\ndem-validate run x.ron\n```\n```diff file=b.ron base=a.ron\n-x\n+y\n```\n",
    )
    .unwrap();
    assert_eq!(
        b[0],
        Block::Commands {
            line: 2,
            exit: 0,
            interrupt: None,
            commands: vec![(
                ["dem-validate", "run", "a b", "--until", "0.1"]
                    .map(String::from)
                    .to_vec(),
                vec!["status  done".to_string()]
            )],
        }
    );
    assert!(matches!(b[1], Block::Commands { exit: 2, .. }));
    assert!(matches!(&b[2], Block::Diff { path, base, .. } if path == "b.ron" && base == "a.ron"));
    assert_eq!(
        patched("a\n  x\nb\n", "-  x\n+  y\n+  z\n").unwrap(),
        "a\n  y\n  z\nb\n"
    );
    assert!(
        patched("x\nx\n", "-x\n+y\n").is_err(),
        "a change must be found once"
    );
    assert!(appears("status ... done", "a\nstatus: all done\n"));
    assert!(!appears("done ... status", "status: all done\n"));
}

#[test]
fn every_command_of_the_guide_runs_as_the_guide_says() {
    let started = Instant::now();
    let blocks = blocks(&guide_text()).unwrap_or_else(|e| panic!("docs/GUIDE.md: {e}"));
    let (root, logs) = scratch();
    let mut gpu: Option<bool> = None;
    let mut pvpython: Option<bool> = None;
    // The output of the last command, or why there is none to check.
    let mut last: Result<String, String> = Err("no command ran yet".into());
    let mut n = 0;
    for b in &blocks {
        match b {
            Block::File { path, text, .. } => write(&root, path, text),
            Block::Diff {
                line,
                path,
                base,
                text,
            } => {
                let base_text = std::fs::read_to_string(root.join(base))
                    .unwrap_or_else(|e| panic!("GUIDE.md line {line}: base {base}: {e}"));
                let t = patched(&base_text, text)
                    .unwrap_or_else(|e| panic!("GUIDE.md line {line}: {e}"));
                write(&root, path, &t);
            }
            Block::Shown => {}
            Block::Output { line, text } => match &last {
                Ok(output) => {
                    for l in text.lines().filter(|l| !l.trim().is_empty()) {
                        assert!(
                            appears(l, output),
                            "GUIDE.md line {line}: the guide quotes\n  {l}\nbut the command printed:\n{output}"
                        );
                    }
                }
                Err(why) => eprintln!("GUIDE.md line {line}: output not checked: {why}"),
            },
            Block::Commands {
                line,
                exit,
                interrupt,
                commands,
            } => {
                for (words, expected) in commands {
                    let shown = words.join(" ");
                    let program = words[0].as_str();
                    if let Some((_, why)) = NOT_RUN.iter().find(|(p, _)| *p == program) {
                        eprintln!("not run: `{shown}`: {why}");
                        last = Err(format!("`{shown}` is not run"));
                        continue;
                    }
                    if program == "pvpython" && !*pvpython.get_or_insert_with(paraview) {
                        eprintln!(
                            "SKIPPED: `{shown}`: pvpython missing (apt-get install -y paraview)"
                        );
                        last = Err(format!("`{shown}` was skipped"));
                        continue;
                    }
                    assert!(
                        program == "dem-validate"
                            || program == "pvpython"
                            || PLAIN.contains(&program),
                        "GUIDE.md line {line}: `{shown}`: this test does not know `{program}`: \
                         run it (PLAIN) or say why not (NOT_RUN) in dem-validate/tests/guide.rs"
                    );
                    // Without an adapter a GPU command must be refused, saying how to get one.
                    let no_gpu = program == "dem-validate"
                        && *exit == 0
                        && needs_gpu(words)
                        && !*gpu.get_or_insert_with(|| dem_gpu::device::Gpu::for_tests().is_some());
                    n += 1;
                    let t0 = Instant::now();
                    let ran = run(&root, &logs, n, words, interrupt.as_deref());
                    eprintln!("{:6.1} s  {shown}", t0.elapsed().as_secs_f64());
                    let out = &ran.output;
                    assert!(
                        !out.contains("panicked"),
                        "GUIDE.md line {line}: `{shown}` panicked:\n{out}"
                    );
                    if no_gpu {
                        assert_eq!(
                            ran.code,
                            Some(2),
                            "GUIDE.md line {line}: `{shown}` without a GPU:\n{out}"
                        );
                        assert!(
                            out.contains("mesa-vulkan-drivers"),
                            "`{shown}` without a GPU:\n{out}"
                        );
                        last = Err(format!("`{shown}` had no GPU"));
                        continue;
                    }
                    assert_eq!(
                        ran.code,
                        Some(*exit),
                        "GUIDE.md line {line}: `{shown}` exited with {:?}, the guide says {exit}:\n{out}",
                        ran.code
                    );
                    for l in expected {
                        assert!(
                            appears(l, out),
                            "GUIDE.md line {line}: `{shown}` did not print\n  {l}\n{out}"
                        );
                    }
                    last = Ok(ran.output);
                }
            }
        }
    }
    eprintln!(
        "the guide's {n} commands ran in {:.1} s",
        started.elapsed().as_secs_f64()
    );
    let _ = std::fs::remove_dir_all(root.parent().unwrap());
}
