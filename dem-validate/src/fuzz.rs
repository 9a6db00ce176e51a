//! `dem-validate fuzz`: hostile scene text on stable Rust. Each input is a
//! scene of data/scenes or data/bad-scenes mutated by a deterministic
//! generator (the project's SplitMix64, one stream per input, so input `i` of
//! seed `s` is the same on every machine and thread count): byte flips,
//! truncations, lines spliced in from another scene, numbers replaced by huge,
//! tiny and non-finite ones (spelt every way RON's lexer might take them),
//! deep nesting. Each is parsed by `Model::parse_with` on a thread of its own
//! under `catch_unwind`, waited for up to a time bound. Asserted: no panic,
//! every error located (a file, a place, a problem and a fix), no input
//! beyond the bound. A failing input is written out to be replayed
//! (`--replay FILE`).

use crate::Failure;
use clap::Args;
use dem_core::model::LoadOptions;
use dem_core::rng::SplitMix64;
use dem_core::{Model, SceneError};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant};

#[derive(Args, Debug)]
pub struct FuzzArgs {
    /// How many mutated inputs to try.
    #[arg(long, default_value_t = 10_000)]
    pub inputs: u64,
    /// The generator's seed: input i of seed s is the same everywhere.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// The longest one input may take to load, ms (a hang is reported, not waited out).
    #[arg(long, default_value_t = 5_000)]
    pub time_bound_ms: u64,
    /// Scene files or folders of them to mutate [default: data/scenes and data/bad-scenes].
    #[arg(long)]
    pub from: Vec<PathBuf>,
    /// The most particles an input may ask for (more is refused at load): keeps
    /// each input quick.
    #[arg(long, default_value_t = 20_000)]
    pub max_particles: u64,
    /// Where failing inputs are written.
    #[arg(long, default_value = "fuzz-failures")]
    pub failures: PathBuf,
    /// Parallel lanes [default: one per core].
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// Loads this one file as the fuzzer would (a failing input written earlier).
    #[arg(long)]
    pub replay: Option<PathBuf>,
}

/// A scene the mutations start from: its path (messages, and the folder
/// shape files are found in) and its text.
struct Seed {
    path: String,
    text: Vec<u8>,
}

/// What loading one input gave.
enum Outcome {
    Model,
    Error(SceneError),
    Panic(String),
    Slow(Duration),
}

/// Numbers a mutation puts in place of one in the text: the extremes of f64
/// and of the integer fields, and NaN and infinity in every spelling RON's
/// lexer might read (most are refused as syntax, which is also fine).
const HOSTILE_NUMBERS: &[&str] = &[
    "0",
    "-0.0",
    "-1",
    "1e308",
    "-1e308",
    "1.7976931348623157e308",
    "1e-308",
    "5e-324",
    "1e999",
    "-1e999",
    "1e-999",
    "-1e-999",
    "NaN",
    "nan",
    "-NaN",
    "+NaN",
    "inf",
    "-inf",
    "+inf",
    "Inf",
    "infinity",
    "-infinity",
    "inf.0",
    "1e",
    "1e+",
    ".",
    "-",
    "+",
    "0x10",
    "0b1",
    "1_000",
    "4294967295",
    "4294967296",
    "18446744073709551615",
    "18446744073709551616",
    "9223372036854775808",
    "-9223372036854775809",
    "1e12",
    "4e9",
    "2000000",
    "1e-30",
    "1e300",
    "1e-300",
    "0.000000000000000000000000000000000000001",
];

pub fn fuzz(args: FuzzArgs) -> Result<(), Failure> {
    let options = LoadOptions {
        allow_outside_paths: false,
        max_particles: Some(args.max_particles),
    };
    let bound = Duration::from_millis(args.time_bound_ms);
    silence_panics();
    if let Some(path) = &args.replay {
        let text = std::fs::read(path).map_err(|e| {
            Failure::BadInput(format!(
                "{}: cannot read: {e}\n  fix: give a failing input written by fuzz",
                path.display()
            ))
        })?;
        let seed = Seed {
            path: path.display().to_string(),
            text,
        };
        let outcome = load(&seed.path, &seed.text, &options, bound);
        let verdict = judge(&outcome);
        eprintln!("{}: {}", seed.path, describe(&outcome));
        return match verdict {
            None => Ok(()),
            Some(why) => Err(Failure::Stopped(why)),
        };
    }
    let seeds = read_seeds(&args.from)?;
    let threads = match args.threads {
        0 => std::thread::available_parallelism().map_or(1, |n| n.get()),
        n => n,
    };
    let started = Instant::now();
    let next = AtomicU64::new(0);
    let tally = std::sync::Mutex::new(Tally::default());
    std::thread::scope(|s| {
        for _ in 0..threads {
            s.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                if i >= args.inputs {
                    break;
                }
                let (from, text) = mutate(&seeds, args.seed, i);
                let t = Instant::now();
                let outcome = load(&seeds[from].path, &text, &options, bound);
                let took = t.elapsed();
                let failure = judge(&outcome);
                let mut tally = tally.lock().expect("no lane panics");
                tally.add(&outcome, took);
                if let Some(why) = failure {
                    let written =
                        write_failure(&args.failures, args.seed, i, &seeds[from].path, &text);
                    tally.failures.push(format!(
                        "input {i} (from {}): {why}; written to {written}",
                        seeds[from].path
                    ));
                }
            });
        }
    });
    let tally = tally.into_inner().expect("no lane panics");
    let wall = started.elapsed().as_secs_f64();
    println!(
        "fuzz: {} inputs from {} scenes, seed {}, {} lanes, in {:.1} s ({:.0} inputs/s): {} loaded as models, {} refused by the parser (line, column), {} refused by the checks (a field's place); slowest {:.1} ms; {} failures",
        args.inputs,
        seeds.len(),
        args.seed,
        threads,
        wall,
        args.inputs as f64 / wall.max(1e-9),
        tally.models,
        tally.syntax,
        tally.checked,
        tally.slowest.as_secs_f64() * 1e3,
        tally.failures.len()
    );
    if tally.failures.is_empty() {
        Ok(())
    } else {
        for f in tally.failures.iter().take(20) {
            eprintln!("  {f}");
        }
        Err(Failure::Stopped(format!(
            "{} of {} inputs failed (a panic, an unlocated error or a hang); replay one with `dem-validate fuzz --replay FILE`",
            tally.failures.len(),
            args.inputs
        )))
    }
}

#[derive(Default)]
struct Tally {
    models: u64,
    syntax: u64,
    checked: u64,
    slowest: Duration,
    failures: Vec<String>,
}

impl Tally {
    fn add(&mut self, outcome: &Outcome, took: Duration) {
        match outcome {
            Outcome::Model => self.models += 1,
            Outcome::Error(e) if e.place.starts_with("line ") => self.syntax += 1,
            Outcome::Error(_) => self.checked += 1,
            _ => {}
        }
        self.slowest = self.slowest.max(took);
    }
}

/// Why an outcome fails the fuzzer, or `None` when it passes.
fn judge(outcome: &Outcome) -> Option<String> {
    match outcome {
        Outcome::Model => None,
        Outcome::Error(e) => {
            let located = !e.file.is_empty() && !e.place.is_empty();
            let worded = !e.problem.is_empty() && !e.fix.is_empty();
            if !(located && worded) {
                return Some(format!("an error without its place or fix: {e:?}"));
            }
            // The parser's messages may quote the input itself; the checks' own never should.
            let shown = e.to_string();
            let checked = !e.place.starts_with("line ");
            (checked && longest_digit_run(&shown) > MAX_DIGITS)
                .then(|| format!("a number spelt out in more than {MAX_DIGITS} digits: {shown}"))
        }
        Outcome::Panic(msg) => Some(format!("panicked: {msg}")),
        Outcome::Slow(bound) => Some(format!("still loading after {} ms", bound.as_millis())),
    }
}

/// The most digits in a row a message may show: a u64 has 20; a number of
/// 1e-300 written out in full (Rust's `{}` of an f64) has 300, and reads as nothing.
const MAX_DIGITS: usize = 24;

fn longest_digit_run(text: &str) -> usize {
    text.split(|c: char| !c.is_ascii_digit())
        .map(str::len)
        .max()
        .unwrap_or(0)
}

fn describe(outcome: &Outcome) -> String {
    match outcome {
        Outcome::Model => "loads as a model".into(),
        Outcome::Error(e) => format!("refused: {e}"),
        Outcome::Panic(msg) => format!("PANICKED: {msg}"),
        Outcome::Slow(bound) => format!("still loading after {} ms", bound.as_millis()),
    }
}

/// Loads `text` on a thread of its own (the default 2 MiB stack, a quarter
/// of the main thread's: what passes here has room to spare in the CLI),
/// waiting at most `bound`. A thread past its bound is left to finish alone.
fn load(file: &str, text: &[u8], options: &LoadOptions, bound: Duration) -> Outcome {
    let (tx, rx) = mpsc::channel();
    let (file, text, options) = (file.to_string(), text.to_vec(), options.clone());
    let spawned = std::thread::Builder::new()
        .name(LOAD_THREAD.into())
        .spawn(move || {
            let text = String::from_utf8_lossy(&text);
            let result = std::panic::catch_unwind(|| Model::parse_with(&text, &file, &options));
            let outcome = match result {
                Ok(Ok(_)) => Outcome::Model,
                Ok(Err(e)) => Outcome::Error(e),
                Err(_) => Outcome::Panic(
                    LAST_PANIC
                        .with(|p| p.borrow_mut().take())
                        .unwrap_or_default(),
                ),
            };
            let _ = tx.send(outcome);
        });
    if let Err(e) = spawned {
        return Outcome::Panic(format!("could not start a thread: {e}"));
    }
    match rx.recv_timeout(bound) {
        Ok(outcome) => outcome,
        Err(_) => Outcome::Slow(bound),
    }
}

thread_local! {
    static LAST_PANIC: std::cell::RefCell<Option<String>> = const { std::cell::RefCell::new(None) };
}

/// Panics of the loads are the fuzzer's findings, not noise: kept (message
/// and place) for the report instead of printed. Any other thread's panic (a
/// bug of the fuzzer itself) is printed as usual.
fn silence_panics() {
    let default = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        if std::thread::current().name() == Some(LOAD_THREAD) {
            LAST_PANIC.with(|p| *p.borrow_mut() = Some(info.to_string()));
        } else {
            default(info);
        }
    }));
}

const LOAD_THREAD: &str = "fuzz-load";

fn read_seeds(from: &[PathBuf]) -> Result<Vec<Seed>, Failure> {
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("../data");
    let roots: Vec<PathBuf> = if from.is_empty() {
        vec![data.join("scenes"), data.join("bad-scenes")]
    } else {
        from.to_vec()
    };
    let mut paths = Vec::new();
    for root in &roots {
        if root.is_dir() {
            let entries = std::fs::read_dir(root).map_err(|e| bad_seed(root, e))?;
            let mut found: Vec<PathBuf> = entries
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.extension().is_some_and(|x| x == "ron"))
                .collect();
            found.sort();
            paths.extend(found);
        } else {
            paths.push(root.clone());
        }
    }
    let mut seeds = Vec::new();
    for path in paths {
        let text = std::fs::read(&path).map_err(|e| bad_seed(&path, e))?;
        seeds.push(Seed {
            path: path.display().to_string(),
            text,
        });
    }
    if seeds.is_empty() {
        return Err(Failure::BadInput(
            "fuzz: no .ron scenes to mutate\n  fix: give --from FILE or FOLDER".into(),
        ));
    }
    Ok(seeds)
}

fn bad_seed(path: &Path, e: std::io::Error) -> Failure {
    Failure::BadInput(format!(
        "{}: cannot read: {e}\n  fix: give scene files or folders with --from",
        path.display()
    ))
}

/// Input `index` of generator `seed`: which scene it came from and its bytes.
fn mutate(seeds: &[Seed], seed: u64, index: u64) -> (usize, Vec<u8>) {
    let mut rng = SplitMix64::new(seed ^ index.wrapping_mul(0xA24B_AED4_963E_E407));
    let from = below(&mut rng, seeds.len());
    let mut text = seeds[from].text.clone();
    for _ in 0..1 + below(&mut rng, 3) {
        match below(&mut rng, 8) {
            0 => flip_byte(&mut rng, &mut text),
            1 => truncate(&mut rng, &mut text),
            2 => {
                let other = &seeds[below(&mut rng, seeds.len())].text;
                splice_line(&mut rng, &mut text, other)
            }
            3 | 4 => replace_number(&mut rng, &mut text),
            5 => nest(&mut rng, &mut text),
            6 => delete_span(&mut rng, &mut text),
            _ => duplicate_span(&mut rng, &mut text),
        }
    }
    (from, text)
}

fn below(rng: &mut SplitMix64, n: usize) -> usize {
    (rng.next_u64() % n.max(1) as u64) as usize
}

fn flip_byte(rng: &mut SplitMix64, text: &mut [u8]) {
    if text.is_empty() {
        return;
    }
    let at = below(rng, text.len());
    text[at] = if rng.next_u64().is_multiple_of(2) {
        text[at] ^ (1 << below(rng, 8))
    } else {
        let set = b"()[]{},:\"'0.e-+ \n\\/";
        set[below(rng, set.len())]
    };
}

fn truncate(rng: &mut SplitMix64, text: &mut Vec<u8>) {
    let at = below(rng, text.len() + 1);
    text.truncate(at);
}

/// Line starts of `text`.
fn lines(text: &[u8]) -> Vec<usize> {
    std::iter::once(0)
        .chain(
            text.iter()
                .enumerate()
                .filter(|c| *c.1 == b'\n')
                .map(|c| c.0 + 1),
        )
        .filter(|&k| k < text.len())
        .collect()
}

fn line_at(text: &[u8], start: usize) -> std::ops::Range<usize> {
    let end = text[start..]
        .iter()
        .position(|&c| c == b'\n')
        .map_or(text.len(), |k| start + k + 1);
    start..end
}

/// A line of `other` (a field, usually) put in place of, or before, a line of `text`.
fn splice_line(rng: &mut SplitMix64, text: &mut Vec<u8>, other: &[u8]) {
    let (ours, theirs) = (lines(text), lines(other));
    if ours.is_empty() || theirs.is_empty() {
        return;
    }
    let piece = other[line_at(other, theirs[below(rng, theirs.len())])].to_vec();
    let target = line_at(text, ours[below(rng, ours.len())]);
    if rng.next_u64().is_multiple_of(2) {
        text.splice(target, piece);
    } else {
        text.splice(target.start..target.start, piece);
    }
}

/// One number of the text replaced by a hostile one.
fn replace_number(rng: &mut SplitMix64, text: &mut Vec<u8>) {
    let mut numbers = Vec::new();
    let mut k = 0;
    while k < text.len() {
        let starts = text[k].is_ascii_digit()
            && (k == 0 || !(text[k - 1].is_ascii_alphanumeric() || text[k - 1] == b'_'));
        if !starts {
            k += 1;
            continue;
        }
        let start = if k > 0 && text[k - 1] == b'-' {
            k - 1
        } else {
            k
        };
        let mut end = k;
        while end < text.len()
            && (text[end].is_ascii_digit()
                || matches!(text[end], b'.' | b'e' | b'E')
                || (matches!(text[end], b'+' | b'-') && matches!(text[end - 1], b'e' | b'E')))
        {
            end += 1;
        }
        numbers.push(start..end);
        k = end;
    }
    if numbers.is_empty() {
        return;
    }
    let at = numbers[below(rng, numbers.len())].clone();
    let with = HOSTILE_NUMBERS[below(rng, HOSTILE_NUMBERS.len())];
    text.splice(at, with.bytes());
}

/// Deep nesting at a random place: up to 10,000 brackets of one kind, closed
/// or not.
fn nest(rng: &mut SplitMix64, text: &mut Vec<u8>) {
    let depth = [10, 127, 128, 129, 1000, 10_000][below(rng, 6)];
    let (open, close) = [(b'[', b']'), (b'(', b')'), (b'{', b'}')][below(rng, 3)];
    let at = below(rng, text.len() + 1);
    let mut piece = vec![open; depth];
    if rng.next_u64().is_multiple_of(2) {
        piece.extend(std::iter::repeat_n(close, depth));
    }
    text.splice(at..at, piece);
}

fn span(rng: &mut SplitMix64, len: usize) -> std::ops::Range<usize> {
    let start = below(rng, len + 1);
    let end = (start + below(rng, 64) + 1).min(len);
    start..end
}

fn delete_span(rng: &mut SplitMix64, text: &mut Vec<u8>) {
    let s = span(rng, text.len());
    text.drain(s);
}

fn duplicate_span(rng: &mut SplitMix64, text: &mut Vec<u8>) {
    let s = span(rng, text.len());
    let piece = text[s.clone()].to_vec();
    text.splice(s.start..s.start, piece);
}

/// Writes a failing input where it can be replayed; returns its path (or why not).
fn write_failure(dir: &Path, seed: u64, index: u64, from: &str, text: &[u8]) -> String {
    let path = dir.join(format!("seed-{seed}-input-{index}.ron"));
    let written = std::fs::create_dir_all(dir).and_then(|_| std::fs::write(&path, text));
    match written {
        Ok(()) => format!("{} (mutated from {from})", path.display()),
        Err(e) => format!("nowhere ({}: {e})", path.display()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn seeds() -> Vec<Seed> {
        vec![
            Seed {
                path: "a.ron".into(),
                text: b"Scene(\n  name: \"a\",\n  end_time: 1.5e-3,\n)\n".to_vec(),
            },
            Seed {
                path: "b.ron".into(),
                text: b"Scene(\n  gravity: (0.0, 0.0, -9.81),\n)\n".to_vec(),
            },
        ]
    }

    #[test]
    fn an_input_is_the_same_for_the_same_seed_and_index() {
        let s = seeds();
        assert_eq!(mutate(&s, 7, 42), mutate(&s, 7, 42));
        let distinct: std::collections::HashSet<Vec<u8>> =
            (0..200).map(|i| mutate(&s, 7, i).1).collect();
        assert!(distinct.len() > 150, "{}", distinct.len());
    }

    #[test]
    fn numbers_are_found_whole_and_replaced() {
        let mut rng = SplitMix64::new(3);
        for _ in 0..50 {
            let mut text = b"x: -9.81e-2, y2: 3".to_vec();
            replace_number(&mut rng, &mut text);
            let s = String::from_utf8(text).unwrap();
            // Only whole numbers go: the `2` of the name `y2` stays, and so does the rest.
            assert!(s.starts_with("x: ") && s.contains(", y2: "), "{s}");
        }
    }

    #[test]
    fn a_panic_fails_and_an_unlocated_error_fails() {
        assert!(judge(&Outcome::Panic("boom".into())).is_some());
        assert!(judge(&Outcome::Slow(Duration::from_millis(5))).is_some());
        assert!(judge(&Outcome::Error(SceneError::new("", "p", "f").in_file("a"))).is_some());
        assert!(judge(&Outcome::Error(SceneError::new("x", "p", "f").in_file("a"))).is_none());
        assert!(judge(&Outcome::Model).is_none());
        let long = SceneError::new("x", format!("{} must be positive", 1e-300), "f").in_file("a");
        assert!(judge(&Outcome::Error(long)).is_some());
    }

    #[test]
    fn deep_nesting_is_refused_with_a_place() {
        // Deep nesting beyond ron's recursion limit is refused with a place, not a stack overflow.
        let text = format!("Scene(name: {}", "[".repeat(10_000));
        let outcome = load(
            "deep.ron",
            text.as_bytes(),
            &LoadOptions::default(),
            Duration::from_secs(30),
        );
        match outcome {
            Outcome::Error(e) => assert!(e.place.starts_with("line 1"), "{e}"),
            _ => panic!("{}", describe(&outcome)),
        }
    }
}
