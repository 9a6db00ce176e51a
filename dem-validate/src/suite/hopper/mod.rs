//! The lab hopper study of the seed paper (docs/reference/lab-hopper.md):
//! half-angles 30, 60 and 90 degrees; dodecahedra, beads of the same mass, and
//! spheres of the dodecahedra's volume and material; several independently
//! generated packings per case. The main study runs the paper's model values
//! (e = 0.4, mu = 0.35 between particles, 0.30 on the walls); the beads also
//! run with the release's bead-file values (e 0.45, mu 0.30, rolling 0.01) as
//! a variant. The cases are the scene files of data/scenes with only the fill
//! seed (and for the main-study beads the material) changed.

use super::cases::Snapshot;
use super::flow_pattern;
use super::stats::mean_sd;
use super::{Case, Check, Ctx, Finished, Metric, Runs, Section, Study};
use crate::chart;
use crate::Failure;
use dem_core::scene::Scene;

pub struct HopperStudy;

pub const ANGLES: [u32; 3] = [30, 60, 90];

/// The particles of a case.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    Dodecahedra,
    /// 8 mm beads, 1600 kg/m^3: the dodecahedra's mass.
    Beads,
    /// Spheres of the dodecahedra's volume and material.
    EqualSpheres,
}

/// The model values of a case.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Values {
    /// The paper's stated values: e = 0.4, mu = 0.35 (walls 0.30).
    Paper,
    /// The release's bead file: e 0.45, mu 0.30, rolling resistance 0.01.
    BeadFile,
}

impl Kind {
    pub fn label(self) -> &'static str {
        match self {
            Kind::Dodecahedra => "dodecahedra",
            Kind::Beads => "beads",
            Kind::EqualSpheres => "equal-volume spheres",
        }
    }
    fn slug(self) -> &'static str {
        match self {
            Kind::Dodecahedra => "dodecahedra",
            Kind::Beads => "beads",
            Kind::EqualSpheres => "equal-spheres",
        }
    }
    /// The scene file and its text.
    fn file(self, angle: u32) -> (&'static str, &'static str) {
        macro_rules! scene {
            ($f:literal) => {
                (
                    concat!("data/scenes/", $f),
                    include_str!(concat!("../../../data/scenes/", $f)),
                )
            };
        }
        match (self, angle) {
            (Kind::Dodecahedra, 30) => scene!("hopper-30-dodecahedra.ron"),
            (Kind::Dodecahedra, 60) => scene!("hopper-60-dodecahedra.ron"),
            (Kind::Dodecahedra, _) => scene!("hopper-90-dodecahedra.ron"),
            (Kind::Beads, 30) => scene!("hopper-30-spheres.ron"),
            (Kind::Beads, 60) => scene!("hopper-60-spheres.ron"),
            (Kind::Beads, _) => scene!("hopper-90-spheres.ron"),
            (Kind::EqualSpheres, 30) => scene!("hopper-30-equal-spheres.ron"),
            (Kind::EqualSpheres, 60) => scene!("hopper-60-equal-spheres.ron"),
            (Kind::EqualSpheres, _) => scene!("hopper-90-equal-spheres.ron"),
        }
    }
    /// A particle-step's cost relative to a sphere's (docs/BENCHMARKS.md).
    fn cost(self) -> f64 {
        match self {
            Kind::Dodecahedra => 8.0,
            _ => 1.0,
        }
    }
}

/// One hopper configuration (all its packings).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Config {
    pub kind: Kind,
    pub angle: u32,
    pub values: Values,
}

impl Config {
    pub fn all() -> Vec<Config> {
        let mut v = Vec::new();
        for kind in [Kind::Dodecahedra, Kind::Beads, Kind::EqualSpheres] {
            for angle in ANGLES {
                v.push(Config {
                    kind,
                    angle,
                    values: Values::Paper,
                });
            }
        }
        for angle in ANGLES {
            v.push(Config {
                kind: Kind::Beads,
                angle,
                values: Values::BeadFile,
            });
        }
        v
    }

    /// e.g. "dodecahedra-60" or "beads-bead-file-60".
    pub fn slug(&self) -> String {
        match self.values {
            Values::Paper => format!("{}-{}", self.kind.slug(), self.angle),
            Values::BeadFile => format!("{}-bead-file-{}", self.kind.slug(), self.angle),
        }
    }

    pub fn label(&self) -> String {
        match self.values {
            Values::Paper => format!("{}, beta = {}", self.kind.label(), self.angle),
            Values::BeadFile => format!("{} (bead file), beta = {}", self.kind.label(), self.angle),
        }
    }

    /// The main study runs every packing; the bead-file variant one (it shows
    /// what the model values change, not the packing spread).
    pub fn packings(&self, ctx: &Ctx) -> u32 {
        match self.values {
            Values::Paper => ctx.packings,
            Values::BeadFile => 1,
        }
    }

    pub fn case_name(&self, packing: u32) -> String {
        format!("hopper/{}-p{packing}", self.slug())
    }

    /// The scene of one packing.
    pub fn case(&self, ctx: &Ctx, packing: u32) -> Result<Case, Failure> {
        let (file, text) = self.kind.file(self.angle);
        let mut scene = Scene::from_ron(text, file)?;
        let mut changes = vec![format!("fill seed {packing}")];
        if self.kind == Kind::Beads && self.values == Values::Paper {
            for m in &mut scene.materials {
                m.restitution = 0.4;
                m.friction = 0.35;
                m.wall_friction = 0.30;
                m.rolling_friction = 0.0;
            }
            scene.contact.rolling_resistance = false;
            changes.push(
                "the paper's values e = 0.4, mu = 0.35, wall mu 0.30, no rolling resistance".into(),
            );
        }
        let hopper = scene.hopper.as_mut().ok_or_else(|| {
            Failure::BadInput(format!("{file}: the hopper study needs a `hopper` scene"))
        })?;
        hopper.fill.seed = packing as u64;
        if ctx.quick {
            hopper.fill.count = QUICK_COUNT;
            hopper.gate_open_time = QUICK_GATE;
            scene.end_time = QUICK_GATE + QUICK_DISCHARGE;
            changes.push(format!(
                "{QUICK_COUNT} particles, gate at {QUICK_GATE} s, {QUICK_DISCHARGE} s after it"
            ));
        }
        scene.output.trace_interval = Some(TRACE_INTERVAL);
        scene.name = self.case_name(packing).replace('/', "-");
        let n = scene.hopper.as_ref().map_or(0, |h| h.fill.count) as f64;
        Ok(Case {
            name: self.case_name(packing),
            // Every case's first packing first; then a costly case's further packings
            // wait for the cheap cases' ones.
            round: 1 + (packing - 1) * self.kind.cost() as u32,
            // A step the scene leaves out is chosen near the seed's (only the order of cases rests on it).
            cost: n * scene.end_time / scene.time_step.unwrap_or(1e-5) * self.kind.cost(),
            scene,
            origin: format!("{file}, {}", changes.join(", ")),
        })
    }
}

/// Particle positions are written this often (the flow-pattern pictures and
/// the layer analysis read them).
pub const TRACE_INTERVAL: f64 = 0.1;
/// The quick suite's hopper: a short bed, one packing.
pub const QUICK_COUNT: usize = 400;
/// A bed of 400 settles in well under 0.4 s (its kinetic energy at the gate is in the report).
pub const QUICK_GATE: f64 = 0.4;
pub const QUICK_DISCHARGE: f64 = 1.0;

impl Study for HopperStudy {
    fn name(&self) -> &'static str {
        "hopper"
    }

    fn cases(&self, ctx: &Ctx) -> Result<Vec<Case>, Failure> {
        let mut v = Vec::new();
        for c in Config::all() {
            if ctx.quick && c.values == Values::BeadFile {
                continue;
            }
            for p in 1..=c.packings(ctx) {
                v.push(c.case(ctx, p)?);
            }
        }
        Ok(v)
    }

    fn analyse(&self, ctx: &Ctx, runs: &Runs) -> Result<Section, Failure> {
        analyse(ctx, runs)
    }
}

/// What one packing of a configuration gave.
struct Packing {
    /// Its fill seed.
    number: u32,
    rate: Option<f64>,
    rate_particles: Option<f64>,
    t50: Option<f64>,
    t90: Option<f64>,
    residual: f64,
    peak_overlap: f64,
    ke_at_gate: Option<f64>,
    status: String,
    /// (s after the gate, discharged fraction of the fill mass).
    curve: Vec<(f64, f64)>,
    /// Particles at the start.
    count: usize,
    /// The flow stopped before the end with particles left (a stable heap).
    stopped_with_heap: bool,
    /// Discharges per second over the run's last 0.3 s (a heap still draining).
    late_rate: f64,
    /// Time simulated after the gate, s.
    after_gate: f64,
    pattern: Option<flow_pattern::Pattern>,
    intermittency: flow_pattern::Intermittency,
}

struct ConfigRuns {
    config: Config,
    origin: String,
    /// The packings that ran to their end.
    packings: Vec<Packing>,
    /// Those that stopped (runaway numerics): left out of every figure.
    stopped: Vec<(u32, String)>,
    first: Option<Frames>,
}

/// Packing 1's scene and frames, for the pictures.
struct Frames {
    scene: Scene,
    snapshots: Vec<Snapshot>,
    /// The volume-equivalent radius of a particle, m.
    radius: f64,
}

fn load_packing(run: &Finished) -> Result<(Packing, Frames), Failure> {
    let scene_path = run.dir.join("scene.ron");
    let text =
        std::fs::read_to_string(&scene_path).map_err(|e| crate::io_failure(&scene_path, e))?;
    let scene = Scene::from_ron(&text, &scene_path.display().to_string())?;
    let h = scene
        .hopper
        .as_ref()
        .ok_or_else(|| Failure::BadInput(format!("{}: no hopper", scene_path.display())))?;
    let gate = h.gate_open_time;
    let fill = run.number(&["fill_mass_kg"]).unwrap_or(0.0);
    let events = run.discharges()?;
    let mut curve = vec![(0.0, 0.0)];
    let mut m = 0.0;
    for e in &events {
        m += e.mass;
        curve.push((e.time - gate, m / fill.max(1e-300)));
    }
    let end = run.number(&["simulated_time_s"]).unwrap_or(scene.end_time);
    curve.push((end - gate, m / fill.max(1e-300)));
    let left = run.number(&["particles_left"]).unwrap_or(0.0);
    let last = events.last().map_or(gate, |e| e.time);
    let snaps = run.snapshots()?;
    let density = scene.materials.first().map_or(1.0, |m| m.density);
    let count = run.number(&["particles_at_start"]).unwrap_or(0.0) as usize;
    let mass = fill / count.max(1) as f64;
    let radius = (3.0 * mass / (4.0 * std::f64::consts::PI * density)).cbrt();
    let diameter = 2.0 * radius;
    let at_gate = snaps.iter().find(|s| s.time >= gate - 1e-9);
    let outline = flow_pattern::Outline::of(h);
    let pattern = match (at_gate, snaps.last()) {
        (Some(g), Some(e)) => {
            let mut p = flow_pattern::pattern(&outline, g, e, &events, gate, diameter);
            p.wall_axis_ratio =
                flow_pattern::wall_axis_ratio(&outline, &snaps, &events, count, diameter);
            Some(p)
        }
        _ => None,
    };
    let flow = |k: &str| run.number(&["flow", k]);
    Ok((
        Packing {
            number: 0,
            rate: flow("steady_rate_kg_s"),
            rate_particles: flow("steady_rate_particles_s"),
            t50: flow("t50_s"),
            t90: flow("t90_s"),
            residual: flow("residual_fraction").unwrap_or(1.0),
            peak_overlap: run.number(&["peak_overlap"]).unwrap_or(f64::NAN),
            ke_at_gate: run.number(&["kinetic_energy_at_gate_j"]),
            status: run.status().to_string(),
            curve,
            count,
            stopped_with_heap: left > 0.0 && end - last > 0.3,
            late_rate: events.iter().filter(|e| e.time > end - 0.3).count() as f64 / 0.3,
            after_gate: end - gate,
            intermittency: flow_pattern::intermittency(&events, gate),
            pattern,
        },
        Frames {
            scene,
            snapshots: snaps,
            radius,
        },
    ))
}

fn collect(ctx: &Ctx, runs: &Runs) -> Result<Vec<ConfigRuns>, Failure> {
    let mut out = Vec::new();
    for config in Config::all() {
        let mut packings = Vec::new();
        let mut stopped = Vec::new();
        let mut first = None;
        for p in 1..=config.packings(ctx) {
            if let Some(run) = runs.get(&config.case_name(p)) {
                if !run.status().starts_with("finished") {
                    stopped.push((p, run.status().to_string()));
                    continue;
                }
                let (mut pk, frames) = load_packing(run)?;
                pk.number = p;
                packings.push(pk);
                if first.is_none() {
                    first = Some(frames);
                }
            }
        }
        if packings.is_empty() && stopped.is_empty() {
            continue;
        }
        let origin = config.case(ctx, 1)?.origin.replace(", fill seed 1", "");
        out.push(ConfigRuns {
            config,
            origin,
            packings,
            stopped,
            first,
        });
    }
    Ok(out)
}

impl ConfigRuns {
    fn values(&self, f: impl Fn(&Packing) -> Option<f64>) -> Vec<f64> {
        self.packings.iter().filter_map(f).collect()
    }
    fn rate(&self) -> (f64, f64, usize) {
        let v = self.values(|p| p.rate);
        let (m, sd) = mean_sd(&v);
        (m, sd, v.len())
    }
}

fn find(all: &[ConfigRuns], kind: Kind, angle: u32, values: Values) -> Option<&ConfigRuns> {
    all.iter()
        .find(|c| c.config.kind == kind && c.config.angle == angle && c.config.values == values)
}

/// `a` flows faster than `b` by more than twice the standard error of the
/// difference of their packing means. A side with one packing has no spread of
/// its own: it is given the other side's relative spread (same hopper, same
/// kind of packing noise), and the text says so.
fn faster(a: &ConfigRuns, b: &ConfigRuns) -> (bool, String) {
    let (ma, mut sa, na) = a.rate();
    let (mb, mut sb, nb) = b.rate();
    let mut borrowed = "";
    if na < 2 && nb >= 2 {
        sa = sb / mb.max(1e-300) * ma;
        borrowed = ", the one-packing side given the other's relative spread";
    } else if nb < 2 && na >= 2 {
        sb = sa / ma.max(1e-300) * mb;
        borrowed = ", the one-packing side given the other's relative spread";
    }
    let se = (sa * sa / na.max(1) as f64 + sb * sb / nb.max(1) as f64).sqrt();
    let diff = ma - mb;
    (
        diff > 2.0 * se && na > 0 && nb > 0,
        format!(
            "{:.4} vs {:.4} kg/s (difference {:+.1} %, {}{borrowed})",
            ma,
            mb,
            100.0 * diff / mb.max(1e-300),
            if se > 0.0 {
                format!("{:.1} standard errors", diff / se)
            } else {
                "one packing each: no spread".into()
            }
        ),
    )
}

fn fmt_opt(v: &[f64], digits: usize) -> String {
    if v.is_empty() {
        return "-".into();
    }
    let (m, sd) = mean_sd(v);
    if v.len() > 1 {
        format!("{m:.digits$} ± {sd:.digits$}")
    } else {
        format!("{m:.digits$}")
    }
}

fn analyse(ctx: &Ctx, runs: &Runs) -> Result<Section, Failure> {
    use std::fmt::Write;
    let all = collect(ctx, runs)?;
    let check = |name: String, expected: String, obtained: String, passed: bool| {
        // The quick suite's short beds are too small to reproduce the findings;
        // there they are reported, and the baseline guards the numbers.
        if ctx.quick {
            Check::report(name, expected, obtained, passed)
        } else {
            Check::assert(name, expected, obtained, passed)
        }
    };
    let mut body = String::new();
    let mut checks = Vec::new();
    let mut metrics = Vec::new();
    let _ = writeln!(
        body,
        "The lab slot hopper of the seed paper (docs/reference/lab-hopper.md): half-angles 30, 60 \
         and 90 degrees; {} packing(s) per case, each an independently generated fill (the \
         fill seed changes the lattice jitter, the initial orientations and speeds). Main study: \
         the paper's model values (e = 0.4, mu = 0.35 between particles, 0.30 on the walls); the \
         beads also with the release's bead-file values (e 0.45, mu 0.30, rolling resistance 0.01) \
         as a variant, one packing each (it shows what the values change). Time is counted from \
         the gate opening. Rates are least-squares lines \
         through the discharged mass between 20 and 80 % of the final discharge. ± is the \
         standard deviation over the packings. Every case folder under `{}/hopper` holds its \
         scene (`scene.ron`), `summary.json`, `discharge_events.csv` and `trace.csv`. Command: \
         `dem-validate suite --only hopper` (resumes: finished cases are kept).\n",
        ctx.packings,
        ctx.work.display()
    );
    let missing: Vec<String> = Config::all()
        .into_iter()
        .filter(|c| !(ctx.quick && c.values == Values::BeadFile))
        .filter_map(|c| {
            let have = all
                .iter()
                .find(|r| r.config == c)
                .map_or(0, |r| r.packings.len());
            let want = c.packings(ctx) as usize;
            (have < want).then(|| format!("{} ({have} of {want} packings)", c.label()))
        })
        .collect();
    if !missing.is_empty() {
        let _ = writeln!(
            body,
            "**Not complete:** {} (run `dem-validate suite --only hopper` to finish them; the \
             finished ones are kept). The checks below use what has been run.\n",
            missing.join("; ")
        );
        checks.push(check(
            "every hopper case run".into(),
            "all packings of every case".into(),
            format!("missing: {}", missing.join("; ")),
            false,
        ));
    }
    let _ = writeln!(
        body,
        "| case | scene | packings | steady rate, kg/s | particles/s | t50, s | t90, s | residual, % | peak overlap, % of r | KE at gate, J | status |\n|---|---|---|---|---|---|---|---|---|---|---|"
    );
    for c in &all {
        let statuses: Vec<&str> = c.packings.iter().map(|p| p.status.as_str()).collect();
        let stopped = statuses.iter().filter(|s| s.starts_with("stopped")).count();
        let _ = writeln!(
            body,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {:.2} (max) | {} | {} |",
            c.config.label(),
            c.origin,
            c.packings.len(),
            fmt_opt(&c.values(|p| p.rate), 4),
            fmt_opt(&c.values(|p| p.rate_particles), 0),
            fmt_opt(&c.values(|p| p.t50), 3),
            fmt_opt(&c.values(|p| p.t90), 3),
            fmt_opt(&c.values(|p| Some(100.0 * p.residual)), 1),
            100.0
                * c.values(|p| Some(p.peak_overlap))
                    .iter()
                    .fold(0.0f64, |a, &b| a.max(b)),
            fmt_opt_e(&c.values(|p| p.ke_at_gate)),
            if stopped > 0 {
                format!("{stopped} stopped")
            } else {
                "finished".into()
            }
        );
        checks.push(Check::assert(
            format!("{}: every packing ran to its end", c.config.label()),
            "no run stopped by the overlap, energy or NaN checks".into(),
            if c.stopped.is_empty() {
                "all finished".into()
            } else {
                c.stopped
                    .iter()
                    .map(|(p, s)| format!("packing {p}: {s}"))
                    .collect::<Vec<_>>()
                    .join("; ")
            },
            c.stopped.is_empty(),
        ));
        for p in &c.packings {
            let key = |q: &str| format!("hopper/{}/{q}", c.config.slug());
            // Floors: one particle of the fill for the residual, 0.1 % of the radius for
            // the peak overlap; rates and times have the packings' spread.
            let one = 1.0 / p.count.max(1) as f64;
            for (q, v, floor) in [
                ("rate_kg_s", p.rate, 0.0),
                ("t50_s", p.t50, 0.0),
                ("residual_fraction", Some(p.residual), one),
                ("peak_overlap", Some(p.peak_overlap), 1e-3),
            ] {
                if let Some(value) = v {
                    metrics.push(Metric {
                        key: key(q),
                        packing: p.number,
                        value,
                        floor,
                    });
                }
            }
        }
        checks.push(Check::report(
            format!(
                "{}: peak overlap under 5 % of the radius (the paper's bound)",
                c.config.label()
            ),
            "< 5 %".into(),
            format!(
                "{:.2} %",
                100.0
                    * c.values(|p| Some(p.peak_overlap))
                        .iter()
                        .fold(0.0f64, |a, &b| a.max(b))
            ),
            c.packings.iter().all(|p| p.peak_overlap < 0.05),
        ));
    }

    body.push_str(&charts(ctx, &all)?);
    checks.extend(findings(&all, &check));
    let patterns = flow_pattern_section(ctx, &all, &mut checks, check)?;
    body.push_str(&patterns);
    body.push_str(&restitution_section(ctx)?);
    let _ = writeln!(
        body,
        "\n### Checks\n\n{}",
        super::section::check_table(&checks)
    );
    Ok(Section {
        title: "The lab hopper study".into(),
        body,
        checks,
        metrics,
    })
}

/// The discharge curves (one chart per kind, the packings' spread as a band)
/// and the flow-rate bars.
fn charts(ctx: &Ctx, all: &[ConfigRuns]) -> Result<String, Failure> {
    use std::fmt::Write;
    let mut body = String::new();
    // Discharge curves with the packings' spread as a band, one chart per kind.
    let _ = writeln!(body, "\n### Discharge curves\n");
    let groups: [(&str, Kind, Values); 4] = [
        ("dodecahedra", Kind::Dodecahedra, Values::Paper),
        ("beads", Kind::Beads, Values::Paper),
        ("equal-spheres", Kind::EqualSpheres, Values::Paper),
        ("beads-bead-file", Kind::Beads, Values::BeadFile),
    ];
    for (slug, kind, values) in groups {
        let series: Vec<chart::Band> = ANGLES
            .iter()
            .filter_map(|&a| find(all, kind, a, values))
            .map(|c| chart::Band {
                label: format!("beta = {} ({} packings)", c.config.angle, c.packings.len()),
                points: band(&c.packings),
            })
            .collect();
        if series.is_empty() {
            continue;
        }
        let file = format!("hopper-discharge-{slug}.svg");
        let label = find(all, kind, 60, values).map_or(slug.to_string(), |c| {
            c.config.label().replace(", beta = 60", "")
        });
        chart::band_chart(
            &ctx.report.join(&file),
            &format!("Lab hopper, {label}: discharged fraction (band: min to max over packings)"),
            (
                "time after the gate opens (s)",
                "discharged fraction of the fill mass",
            ),
            1.0,
            &series,
        )
        .map_err(|e| Failure::Stopped(format!("{file}: chart not written: {e}")))?;
        let _ = writeln!(body, "![{label}]({file})\n");
    }
    let bars: Vec<(String, usize, f64, f64, f64)> = all
        .iter()
        .map(|c| {
            let v = c.values(|p| p.rate);
            let (m, _) = mean_sd(&v);
            let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = v.iter().copied().fold(0.0, f64::max);
            let group = match (c.config.kind, c.config.values) {
                (Kind::Dodecahedra, _) => 0,
                (Kind::Beads, Values::Paper) => 1,
                (Kind::EqualSpheres, _) => 2,
                (Kind::Beads, Values::BeadFile) => 3,
            };
            let short = match (c.config.kind, c.config.values) {
                (Kind::Dodecahedra, _) => "dodec",
                (Kind::Beads, Values::Paper) => "beads",
                (Kind::EqualSpheres, _) => "eq. sph",
                (Kind::Beads, Values::BeadFile) => "beads*",
            };
            (
                format!("{short} {}", c.config.angle),
                group,
                m,
                if lo.is_finite() { lo } else { m },
                hi.max(m),
            )
        })
        .collect();
    if !bars.is_empty() {
        let file = "hopper-rates.svg";
        chart::bar_chart(
            &ctx.report.join(file),
            "Steady mass flow rate (bar: mean; line: min to max over packings; * bead-file values)",
            "kg/s",
            &bars,
        )
        .map_err(|e| Failure::Stopped(format!("{file}: chart not written: {e}")))?;
        let _ = writeln!(body, "![flow rates]({file})\n");
    }

    Ok(body)
}

/// The paper's findings, as checks with margins from the packings' spread.
fn findings(
    all: &[ConfigRuns],
    check: &impl Fn(String, String, String, bool) -> Check,
) -> Vec<Check> {
    let mut checks = Vec::new();
    // The paper's findings.
    for kind in [Kind::Dodecahedra, Kind::Beads, Kind::EqualSpheres] {
        let (Some(a30), Some(a60), Some(a90)) = (
            find(all, kind, 30, Values::Paper),
            find(all, kind, 60, Values::Paper),
            find(all, kind, 90, Values::Paper),
        ) else {
            continue;
        };
        let (f1, s1) = faster(a30, a60);
        let (f2, s2) = faster(a30, a90);
        checks.push(check(
            format!("{}: beta = 30 discharges fastest", kind.label()),
            "rate(30) > rate(60), rate(90), by > 2 standard errors".into(),
            format!("30 vs 60: {s1}; 30 vs 90: {s2}"),
            f1 && f2,
        ));
        let heap = a90.packings.iter().all(|p| p.residual > 0.01);
        let stable = a90.packings.iter().filter(|p| p.stopped_with_heap).count();
        let after = a90.values(|p| Some(p.after_gate));
        checks.push(check(
            format!("{}: beta = 90 does not empty", kind.label()),
            "every packing leaves > 1 % of the fill at the end of the run (the paper: not completely)".into(),
            format!(
                "residual {} % at {} s after the gate; the heap has stopped in {stable} of {} \
                 packings (the others still drain, {} particles/s over the last 0.3 s)",
                fmt_opt(&a90.values(|p| Some(100.0 * p.residual)), 1),
                fmt_opt(&after, 1),
                a90.packings.len(),
                fmt_opt(
                    &a90.packings
                        .iter()
                        .filter(|p| !p.stopped_with_heap)
                        .map(|p| p.late_rate)
                        .collect::<Vec<_>>(),
                    0
                ),
            ),
            heap,
        ));
        let (slower, s) = faster(a90, a60);
        let (quicker, s_) = faster(a60, a90);
        let (name, expect, ok, said) = if kind == Kind::Dodecahedra {
            (
                "dodecahedra: beta = 60 slower than beta = 90 (paper)",
                "rate(60) < rate(90)",
                slower,
                s,
            )
        } else {
            (
                "beta = 60 faster than beta = 90 (paper, spheres)",
                "rate(60) > rate(90)",
                quicker,
                s_,
            )
        };
        checks.push(Check::report(
            if kind == Kind::Dodecahedra {
                name.to_string()
            } else {
                format!("{}: {name}", kind.label())
            },
            expect.into(),
            if kind == Kind::Dodecahedra {
                format!("90 vs 60: {said}")
            } else {
                format!("60 vs 90: {said}")
            },
            ok,
        ));
    }
    for angle in ANGLES {
        let Some(d) = find(all, Kind::Dodecahedra, angle, Values::Paper) else {
            continue;
        };
        for kind in [Kind::EqualSpheres, Kind::Beads] {
            if let Some(s) = find(all, kind, angle, Values::Paper) {
                let (ok, said) = faster(s, d);
                checks.push(check(
                    format!("beta = {angle}: {} faster than dodecahedra", kind.label()),
                    "rate(spheres) > rate(dodecahedra), by > 2 standard errors".into(),
                    said,
                    ok,
                ));
            }
        }
    }

    checks
}

/// The packings' discharge curves on a common grid: (t, min, mean, max).
fn band(packings: &[Packing]) -> Vec<(f64, f64, f64, f64)> {
    let t_end = packings
        .iter()
        .filter_map(|p| p.curve.last().map(|c| c.0))
        .fold(0.0f64, f64::max);
    let at = |curve: &[(f64, f64)], t: f64| -> f64 {
        match curve.partition_point(|c| c.0 <= t) {
            0 => 0.0,
            k => curve[k - 1].1,
        }
    };
    let steps = 200;
    (0..=steps)
        .map(|k| {
            let t = t_end * k as f64 / steps as f64;
            let v: Vec<f64> = packings.iter().map(|p| at(&p.curve, t)).collect();
            let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            (t, lo, mean_sd(&v).0, hi)
        })
        .collect()
}

fn flow_pattern_section(
    ctx: &Ctx,
    all: &[ConfigRuns],
    checks: &mut Vec<Check>,
    check: impl Fn(String, String, String, bool) -> Check,
) -> Result<String, Failure> {
    use flow_pattern::FlowClass;
    use std::fmt::Write;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "\n### Flow pattern, arching and intermittency\n\n\
         At the gate opening every particle is tagged by its initial layer ({} layers of equal \
         count, 1 = bottom) and by its lateral place xi = |x - axis| / local half-width (axis: \
         xi < 1/3; wall: xi > 2/3; the local half-width narrows along the sloping floors). \
         Times are medians over the tagged particles, s after the gate; a particle that never \
         leaves counts as later than any (\"stays\" when more than half stay). **Criterion:** a \
         run is *funnel flow* when the bottom layer's wall particles leave after the top layer's \
         axis particles, or never (last in, first out: a channel over the outlet drains the top \
         first while the sides stand); otherwise *mass flow* (first in, first out). Stagnant: \
         the fraction of the fill that never left and moved less than one diameter. \
         Intermittency: the discharge counted in {} s windows over the steady part (the 20th to the 80th percentile of the discharges), \
         its coefficient of variation (CV) beside that of a Poisson stream of the same mean \
         rate, and stoppages: pauses between discharges longer than {} s before 90 % of the \
         discharge (arches that form and break). v_wall / v_axis: the coarse-grained downward \
         velocity (a Gaussian kernel one diameter wide, as `run --fields` computes it) {} \
         diameters from the side walls over that on the axis, {} diameters above the top of the \
         sloping floors, over the trace frames between 20 and 60 % discharged (Ketterhagen et \
         al. 2009 call a hopper mass flow above {}; reported beside the layer criterion, which \
         decides).\n",
        flow_pattern::LAYERS,
        flow_pattern::WINDOW,
        flow_pattern::STOPPAGE,
        flow_pattern::RATIO_WALL_D,
        flow_pattern::RATIO_HEIGHT_D,
        flow_pattern::MASS_FLOW_INDEX
    );
    let _ = writeln!(
        s,
        "| case | pattern (packings) | layer medians, bottom to top (packing 1), s | axis / wall medians per layer (packing 1), s | bottom-layer wall / top-layer axis (packing 1), s | stagnant, % | v_wall / v_axis | CV (Poisson) | stoppages (longest pause, s) |\n|---|---|---|---|---|---|---|---|---|"
    );
    let show = |t: Option<f64>| t.map_or("stays".to_string(), |t| format!("{t:.2}"));
    for c in all {
        let pats: Vec<&flow_pattern::Pattern> = c
            .packings
            .iter()
            .filter_map(|p| p.pattern.as_ref())
            .collect();
        let funnel = pats.iter().filter(|p| p.class == FlowClass::Funnel).count();
        let mass = pats.iter().filter(|p| p.class == FlowClass::Mass).count();
        let Some(first) = pats.first() else {
            continue;
        };
        let layers: Vec<String> = first.layers.iter().map(|l| show(l.all)).collect();
        let im: Vec<&flow_pattern::Intermittency> =
            c.packings.iter().map(|p| &p.intermittency).collect();
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} / {} | {} | {} | {} ({}) | {} ({:.3}) |",
            c.config.label(),
            if funnel * 2 > pats.len() {
                format!("funnel ({funnel} of {})", pats.len())
            } else if mass * 2 > pats.len() {
                format!("mass ({mass} of {})", pats.len())
            } else {
                format!(
                    "undetermined (mass {mass}, funnel {funnel} of {})",
                    pats.len()
                )
            },
            layers.join(", "),
            first
                .layers
                .iter()
                .map(|l| format!("{}/{}", show(l.axis), show(l.wall)))
                .collect::<Vec<_>>()
                .join(", "),
            show(first.layers.first().and_then(|l| l.wall)),
            show(first.layers.last().and_then(|l| l.axis)),
            fmt_opt(
                &pats
                    .iter()
                    .map(|p| 100.0 * p.stagnant_fraction)
                    .collect::<Vec<_>>(),
                1
            ),
            fmt_opt(
                &pats
                    .iter()
                    .filter_map(|p| p.wall_axis_ratio)
                    .collect::<Vec<_>>(),
                2
            ),
            fmt_opt(&im.iter().map(|i| i.cv).collect::<Vec<_>>(), 2),
            fmt_opt(&im.iter().map(|i| i.poisson_cv).collect::<Vec<_>>(), 2),
            im.iter().map(|i| i.stoppages).sum::<usize>(),
            im.iter().map(|i| i.longest_gap).fold(0.0f64, f64::max),
        );
        if c.config.kind == Kind::Dodecahedra && c.config.values == Values::Paper {
            let want = if c.config.angle == 90 {
                FlowClass::Funnel
            } else {
                FlowClass::Mass
            };
            let got = pats.iter().filter(|p| p.class == want).count();
            checks.push(check(
                format!(
                    "dodecahedra, beta = {}: {} (paper, Figure 5)",
                    c.config.angle,
                    want.label()
                ),
                format!("{} in most packings", want.label()),
                format!("{got} of {}", pats.len()),
                got * 2 > pats.len(),
            ));
        }
    }
    let _ = writeln!(
        s,
        "\nPictures: a front view through the depth (nearer particles drawn over farther ones, \
         which are darker), particles coloured by their layer at the gate opening; panels at the \
         gate opening and when 20, 40 and 60 % of the fill has left (packing 1; the trace is \
         written every {TRACE_INTERVAL} s, the nearest earlier frame is shown).\n"
    );
    for c in all {
        let (Some(frames), Some(pk)) = (&c.first, c.packings.first()) else {
            continue;
        };
        let Some(pattern) = &pk.pattern else { continue };
        let Some(h) = frames.scene.hopper.as_ref() else {
            continue;
        };
        let file = format!("pattern-{}.png", c.config.slug());
        let gate = h.gate_open_time;
        let time_at = |f: f64| pk.curve.iter().find(|c| c.1 >= f).map(|c| c.0 + gate);
        let frame = |t: f64| frames.snapshots.iter().rev().find(|s| s.time <= t + 1e-9);
        let panels: Vec<&Snapshot> = [Some(gate), time_at(0.2), time_at(0.4), time_at(0.6)]
            .into_iter()
            .flatten()
            .filter_map(frame)
            .collect();
        let Some(g) = panels.first() else { continue };
        let top = g
            .positions
            .iter()
            .map(|p| p[2])
            .fold(h.outlet_height, f64::max)
            + 0.015;
        let radius = frames.radius;
        flow_pattern::picture(
            &ctx.report.join(&file),
            &flow_pattern::Outline::of(h),
            &panels,
            &pattern.layer_of,
            radius,
            top,
        )
        .map_err(|e| Failure::Stopped(format!("{file}: picture not written: {e}")))?;
        let _ = writeln!(
            s,
            "**{}** ({}): ![{}]({file})\n",
            c.config.label(),
            pattern.class.label(),
            c.config.label()
        );
    }
    Ok(s)
}

/// The restitution that the hopper's time step actually gives: a binary
/// impact and a wall impact of each hopper particle's mass, at dt = 1e-5 s.
fn restitution_section(ctx: &Ctx) -> Result<String, Failure> {
    use std::fmt::Write;
    let mut s = String::from(
        "\n### The restitution the hopper's time step gives\n\n\
         The lab stiffness (3.2e5 N/m) and dt = 1e-5 s resolve a contact in about 8 steps, which \
         is coarse: velocity Verlet with the dashpot then gives a restitution that differs from \
         the material's. Measured on a head-on impact at 0.5 m/s (two spheres of the hopper \
         particle's mass, and one on a wall), the same law and step as the hopper runs:\n\n\
         | particles | impact | e given | e obtained | contact time, s | steps per contact |\n|---|---|---|---|---|---|\n",
    );
    for (kind, values) in [
        (Kind::Dodecahedra, Values::Paper),
        (Kind::Beads, Values::Paper),
        (Kind::Beads, Values::BeadFile),
    ] {
        let config = Config {
            kind,
            angle: 60,
            values,
        };
        let case = config.case(ctx, 1)?;
        let scene = &case.scene;
        let model = dem_core::Model::from_scene(scene, &case.origin)?;
        let m = model.particles.first().map_or(0.0, |p| p.mass);
        let material = scene
            .materials
            .first()
            .cloned()
            .ok_or_else(|| Failure::BadInput(format!("{}: no material", case.origin)))?;
        let density = material.density;
        let r = (3.0 * m / (4.0 * std::f64::consts::PI * density)).cbrt();
        for wall in [false, true] {
            let (e, tc) = impact(scene, &material, r, wall)?;
            let label = match (kind, values) {
                (Kind::Dodecahedra, _) => "dodecahedra's mass (e 0.4)",
                (_, Values::Paper) => "beads (e 0.4)",
                (_, Values::BeadFile) => "beads, bead file (e 0.45)",
            };
            let _ = writeln!(
                s,
                "| {label} | {} | {} | {e:.4} | {tc:.3e} | {:.1} |",
                if wall { "on a wall" } else { "binary" },
                material.restitution,
                tc / model.time_step
            );
        }
    }
    Ok(s)
}

/// Restitution and contact time of a head-on impact at 0.5 m/s.
fn impact(
    hopper: &Scene,
    material: &dem_core::physics::material::Material,
    r: f64,
    wall: bool,
) -> Result<(f64, f64), Failure> {
    use dem_core::scene::{ParticleSource, Shape, Wall, WallShape};
    use dem_core::{Backend, Fields};
    let v0 = 0.5;
    let ball = |x: f64, v: f64| ParticleSource::Particle {
        shape: Shape::Sphere { radius: r },
        material: material.name.clone(),
        position: [x, 0.0, 0.0],
        velocity: [v, 0.0, 0.0],
        angular_velocity: [0.0; 3],
        orientation: [1.0, 0.0, 0.0, 0.0],
    };
    let gap = 1e-3 * r;
    let mut scene = Scene::from_ron(
        "(name: \"impact\", gravity: (0.0, 0.0, 0.0), time_step: 1e-5, end_time: 1.0, materials: [])",
        "restitution check",
    )?;
    scene.time_step = hopper.time_step;
    scene.materials = vec![material.clone()];
    scene.contact = hopper.contact.clone();
    if wall {
        scene.particles = vec![ball(r + gap, -v0)];
        scene.walls = vec![Wall {
            name: "wall".into(),
            shape: WallShape::Plane {
                point: [0.0; 3],
                normal: [1.0, 0.0, 0.0],
            },
            removed_at: None,
            material: None,
            motion: None,
        }];
    } else {
        scene.particles = vec![ball(-r - gap, v0), ball(r + gap, -v0)];
    }
    let model = dem_core::Model::from_scene(&scene, "restitution check")?;
    let dt = model.time_step;
    let mut b = dem_cpu::CpuBackend::<f64>::new(
        &model,
        dem_cpu::CpuOptions {
            threads: 1,
            ..Default::default()
        },
    )?;
    let (mut touching, mut first, mut last) = (false, None, 0.0);
    for _ in 0..100_000 {
        b.step(1).map_err(|e| Failure::Stopped(e.to_string()))?;
        let st = b.query(Fields::NONE).summary;
        if st.contacts > 0 {
            touching = true;
            first.get_or_insert(st.time);
            last = st.time;
        } else if touching {
            break;
        }
    }
    let st = b.query(Fields::MOTION);
    let speed = |k: usize| st.velocities[k][0];
    let e = if wall {
        speed(0) / v0
    } else {
        let k_left = if st.positions[0][0] < st.positions[1][0] {
            0
        } else {
            1
        };
        (speed(1 - k_left) - speed(k_left)) / (2.0 * v0)
    };
    // Contacts counted at force evaluations: from the first to the last step in contact.
    Ok((e, last - first.unwrap_or(0.0) + dt))
}

/// Mean (± sd) in scientific notation.
fn fmt_opt_e(v: &[f64]) -> String {
    if v.is_empty() {
        return "-".into();
    }
    let (m, sd) = mean_sd(v);
    if v.len() > 1 {
        format!("{m:.2e} ± {sd:.1e}")
    } else {
        format!("{m:.2e}")
    }
}
