//! Bounds that keep a mistaken or hostile scene from taking the machine with
//! it: how many particles memory holds, how many steps a run may take, how
//! small a particle may be beside the region it fills, how large a mesh or a
//! file may be, and where a file may lie. Each is checked before anything is
//! generated, allocated or read, and refused with a `SceneError` that gives the
//! figures (never a file's contents). docs/DESIGN.md, "Limits", says why
//! these bounds.

use crate::error::SceneError;
use crate::scene::{ParticleSource, Region, Scene};
use std::path::{Path, PathBuf};

/// What loading a scene may do beyond its defaults.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LoadOptions {
    /// Shape files may lie outside the scene file's folder (by default they
    /// must be inside it, after links are followed). `Model::load` also sets
    /// this when the environment has `DEM_ALLOW_OUTSIDE_PATHS=1`.
    pub allow_outside_paths: bool,
    /// The most particles accepted, below what memory allows (the fuzzer
    /// keeps each input quick with it); `None`: memory and u32 ids decide.
    pub max_particles: Option<u64>,
}

impl LoadOptions {
    /// The defaults, with `DEM_ALLOW_OUTSIDE_PATHS=1` read from the environment.
    pub fn from_env() -> Self {
        Self {
            allow_outside_paths: std::env::var("DEM_ALLOW_OUTSIDE_PATHS").as_deref() == Ok("1"),
            max_particles: None,
        }
    }
}

/// Memory a particle costs, bytes, as assumed by the memory check: the
/// particle list (`ParticleInit`, about 200 B, dropped once the backend has
/// its copy) plus the backend's state (positions, velocities, orientations,
/// forces and torques in f64, the grid, Verlet lists of ~30 partners and the
/// pairs-once slots with their springs: 250 B per sphere gathering, about
/// 750 B with pairs once, docs/BENCHMARKS.md). A round kilobyte covers both.
pub const BYTES_PER_PARTICLE: u64 = 1024;

/// Particle ids are u32 in both backends.
pub const MAX_PARTICLES: u64 = u32::MAX as u64;

/// The most steps a run may take: at a million steps a minute, two years.
pub const MAX_STEPS: f64 = 1e12;

/// The speed the estimates assume, particle-steps per second (the CPU
/// backend's order on a few cores, docs/BENCHMARKS.md).
pub const ESTIMATED_RATE: f64 = 3e6;

/// A run estimated longer than this gets its estimate printed, s.
pub const NOTE_RUN_LONGER_THAN: f64 = 600.0;

/// Scene and shape files larger than this are refused before they are read.
pub const MAX_FILE_BYTES: u64 = 64 << 20;

/// The most triangles of one mesh wall, and points of one hull or shape file.
pub const MAX_MESH_TRIANGLES: usize = 1_000_000;
pub const MAX_SHAPE_POINTS: usize = 1_000_000;

/// The smallest bounding radius beside the region a source fills: below a
/// millionth of its size, f32 positions (the GPU's) cannot place a particle
/// within a tenth of its radius, and f64 ones lose overlaps of 1e-3 r.
pub const MIN_RADIUS_OF_REGION: f64 = 1e-6;

/// Absolute bounds on a bounding radius, m: below a nanometre the contact
/// mechanics of DEM mean nothing (and a volume underflows long before the
/// f64 limit); above a thousand kilometres nothing granular is meant.
pub const MIN_RADIUS: f64 = 1e-9;
pub const MAX_RADIUS: f64 = 1e6;

/// The most lattice sites a `Lattice` source may span: the fill visits them
/// in order, so a region of a thousand diameters each way is searched in
/// about a second even when walls exclude most of it.
pub const MAX_LATTICE_SITES: f64 = 1e9;

/// Memory the operating system says is available, bytes (`MemAvailable` of
/// /proc/meminfo); `None` where there is no such file.
pub fn available_memory() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib.saturating_mul(1024))
}

/// How many particles each source of a scene asks for, with its place.
fn requested(scene: &Scene) -> Vec<(String, u64)> {
    let mut out = Vec::new();
    if let Some(h) = &scene.hopper {
        out.push(("hopper.fill.count".to_string(), h.fill.count as u64));
    }
    for (i, p) in scene.particles.iter().enumerate() {
        match p {
            ParticleSource::Particle { .. } => out.push((format!("particles[{i}]"), 1)),
            ParticleSource::Lattice { count, .. } | ParticleSource::Random { count, .. } => {
                out.push((format!("particles[{i}].count"), *count as u64))
            }
            // A mass rate's count is known once the shapes are: checked there (model/pour.rs).
            ParticleSource::Pour { rate, .. } => {
                if let crate::scene::PourRate::Count(n) = rate {
                    out.push((format!("particles[{i}].rate"), *n as u64))
                }
            }
        }
    }
    out
}

/// The particle count must fit the ids, the memory and `options`: checked
/// before any particle is generated. The place is the largest source.
pub fn check_particle_count(scene: &Scene, options: &LoadOptions) -> Result<(), SceneError> {
    let sources = requested(scene);
    let total = sources.iter().fold(0u64, |t, s| t.saturating_add(s.1));
    let Some((place, largest)) = sources.iter().max_by_key(|s| s.1) else {
        return Ok(());
    };
    let share = if sources.len() > 1 {
        format!(" ({largest} from here, {total} in all)")
    } else {
        String::new()
    };
    let bytes = total.saturating_mul(BYTES_PER_PARTICLE);
    if let Some(available) = available_memory() {
        if bytes > available {
            return Err(SceneError::new(
                place.as_str(),
                format!(
                    "{total} particles{share} need about {} at {BYTES_PER_PARTICLE} bytes a particle, but this machine has {} available",
                    bytes_in_words(bytes),
                    bytes_in_words(available)
                ),
                format!(
                    "lower the count to at most {} here, or run on a machine with more memory",
                    available / BYTES_PER_PARTICLE
                ),
            ));
        }
    }
    if total > MAX_PARTICLES {
        return Err(SceneError::new(
            place.as_str(),
            format!("{total} particles{share} are more than particle ids (u32) can number ({MAX_PARTICLES})"),
            format!("lower the count to at most {MAX_PARTICLES}"),
        ));
    }
    if let Some(max) = options.max_particles {
        if total > max {
            return Err(SceneError::new(
                place.as_str(),
                format!("{total} particles{share} are more than this load allows ({max})"),
                format!("lower the count to at most {max}"),
            ));
        }
    }
    Ok(())
}

/// "1.92e11 bytes (179 GiB)".
fn bytes_in_words(b: u64) -> String {
    format!(
        "{:.3e} bytes ({:.1} GiB)",
        b as f64,
        b as f64 / (1u64 << 30) as f64
    )
}

/// How long a run is: steps, and wall time at [`ESTIMATED_RATE`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunLength {
    pub steps: f64,
    pub particles: usize,
    /// s, at [`ESTIMATED_RATE`].
    pub wall_time: f64,
}

impl RunLength {
    pub fn new(end_time: f64, time_step: f64, particles: usize) -> Self {
        let steps = (end_time / time_step).round();
        Self {
            steps,
            particles,
            wall_time: steps * particles.max(1) as f64 / ESTIMATED_RATE,
        }
    }
}

impl std::fmt::Display for RunLength {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{:.3e} steps of {} particles: about {} at {ESTIMATED_RATE:.0e} particle-steps/s",
            self.steps,
            self.particles,
            duration_in_words(self.wall_time)
        )
    }
}

/// A duration a person reads: "42 s", "3.5 min", "2.1 h", "4.0 days", "3.2e5 years".
pub fn duration_in_words(s: f64) -> String {
    const YEAR: f64 = 365.25 * 86400.0;
    if s < 60.0 {
        format!("{s:.0} s")
    } else if s < 3600.0 {
        format!("{:.1} min", s / 60.0)
    } else if s < 86400.0 {
        format!("{:.1} h", s / 3600.0)
    } else if s < YEAR {
        format!("{:.1} days", s / 86400.0)
    } else {
        format!("{:.2e} years", s / YEAR)
    }
}

/// `end_time / time_step` must be a number of steps a run can take; `place`
/// names the field that set the end ("end_time", or the command line's).
pub fn check_run_length(
    place: &str,
    end_time: f64,
    time_step: f64,
    particles: usize,
) -> Result<RunLength, SceneError> {
    let run = RunLength::new(end_time, time_step, particles);
    if !(run.steps.is_finite() && run.steps <= MAX_STEPS) {
        return Err(SceneError::new(
            place,
            format!(
                "{end_time:.3e} s at a time step of {time_step:.3e} s is {:.3e} steps (more than {MAX_STEPS:e}): {}",
                run.steps,
                if run.wall_time.is_finite() {
                    format!("about {} at {ESTIMATED_RATE:.0e} particle-steps/s", duration_in_words(run.wall_time))
                } else {
                    "a run that would never end".to_string()
                }
            ),
            "shorten end_time to the time that matters, or lengthen time_step (leave it out to have it chosen from the contacts)",
        ));
    }
    Ok(run)
}

/// What `dem-validate run` prints before a long run (`None` for a short one).
pub fn long_run_note(run: &RunLength) -> Option<String> {
    (run.wall_time > NOTE_RUN_LONGER_THAN).then(|| format!("this run takes {run}"))
}

/// A particle's bounding radius must be a size DEM means (`place` names the
/// radius or size field).
pub fn check_radius(place: &str, radius: f64) -> Result<(), SceneError> {
    if !(MIN_RADIUS..=MAX_RADIUS).contains(&radius) {
        return Err(SceneError::new(
            place,
            format!("the particle's bounding radius {radius:e} m is outside [{MIN_RADIUS:e}, {MAX_RADIUS:e}] m: at that scale the contact mechanics and the arithmetic of positions mean nothing"),
            "give the size in m (a bead of 8 mm is radius 0.004); for shape files, scale converts file units to m",
        ));
    }
    Ok(())
}

/// A generated source's particles must be large enough beside its region to
/// be placed, and its lattice small enough to search.
pub fn check_region_scale(
    place: &str,
    radius_place: &str,
    radius: f64,
    region: &Region,
    lattice_spacing: Option<f64>,
) -> Result<(), SceneError> {
    let extent = (0..3)
        .map(|k| region.max[k] - region.min[k])
        .fold(0.0, f64::max);
    let far = (0..3)
        .map(|k| region.max[k].abs().max(region.min[k].abs()))
        .fold(extent, f64::max);
    if radius < MIN_RADIUS_OF_REGION * far {
        return Err(SceneError::new(
            radius_place,
            format!(
                "the bounding radius {radius:e} m is {:.1e} of the scale of where it is placed ({far:.3e} m: its region's size or distance from the origin): positions cannot resolve such a particle there",
                radius / far
            ),
            format!("give the size in m, at least {:.1e} m there, or place the particles nearer the origin", MIN_RADIUS_OF_REGION * far),
        ));
    }
    if let Some(spacing) = lattice_spacing {
        let sites: f64 = (0..3)
            .map(|k| ((region.max[k] - region.min[k]) / spacing).max(1.0))
            .product();
        if sites > MAX_LATTICE_SITES {
            return Err(SceneError::new(
                format!("{place}.region"),
                format!("spans {sites:.3e} lattice sites at this spacing ({spacing:.3e} m), more than the {MAX_LATTICE_SITES:e} the fill would search"),
                "fit the region to the particles: the lattice fills it from the bottom up",
            ));
        }
    }
    Ok(())
}

/// Random sequential addition of equal spheres jams at a solid fraction of
/// 0.384 in three dimensions (Torquato, Uche & Stillinger, Phys. Rev. E 74,
/// 061308, 2006), less beside walls: a `Random` source asking for more of its
/// region can never be placed, and would search 200 tries a particle to find so.
/// Checked from [`RANDOM_CHECKED_FROM`] particles: a few may fill a small box
/// beyond it (one sphere in a cube of its diameter fills 52 %), and a few are
/// quick to search anyway.
pub const RANDOM_JAMMING_FRACTION: f64 = 0.384;
pub const RANDOM_CHECKED_FROM: usize = 1000;

/// A `Random` source's bounding spheres must fill less of its region than
/// random placement can reach.
pub fn check_random_fraction(
    place: &str,
    count: usize,
    radius: f64,
    region: &Region,
) -> Result<(), SceneError> {
    let volume: f64 = (0..3).map(|k| region.max[k] - region.min[k]).product();
    let fraction = count as f64 * 4.0 / 3.0 * std::f64::consts::PI * radius.powi(3) / volume;
    if count >= RANDOM_CHECKED_FROM && fraction > RANDOM_JAMMING_FRACTION {
        return Err(SceneError::new(
            format!("{place}.count"),
            format!(
                "{count} particles of bounding radius {radius:.3e} m would fill {:.0} % of the region, and random placement jams near 38 % solids{}",
                100.0 * fraction,
                super::units::size_hint(radius, region)
            ),
            format!(
                "enlarge the region, lower the count to below {:.0}, or use Lattice",
                RANDOM_JAMMING_FRACTION * count as f64 / fraction
            ),
        ));
    }
    Ok(())
}

/// A list the scene writes out must not be larger than `max` (`what`: "triangles").
pub fn check_list_size(place: &str, len: usize, max: usize, what: &str) -> Result<(), SceneError> {
    if len > max {
        return Err(SceneError::new(
            place,
            format!("has {len} {what}, more than {max}"),
            format!("simplify it to at most {max} {what}"),
        ));
    }
    Ok(())
}

/// A file a scene names (a shape file), before it is read: a regular file,
/// at most [`MAX_FILE_BYTES`], inside `dir` (the scene's folder, links
/// followed) unless `options` allow otherwise. `Err((problem, fix))`; the
/// messages name the path as written, never the contents.
pub fn check_named_file(
    dir: &Path,
    written: &str,
    options: &LoadOptions,
) -> Result<PathBuf, (String, String)> {
    // Shown as the scene's folder joined with the path as written.
    let joined = dir.join(written);
    // A scene named without a folder ("scene.ron") is in the current one.
    let dir = if dir.as_os_str().is_empty() {
        Path::new(".")
    } else {
        dir
    };
    let real = dir.join(written).canonicalize().map_err(|e| {
        (
            format!("cannot open shape file `{}`: {e}", joined.display()),
            "check the path (relative to the scene file) and that the file exists and is readable"
                .to_string(),
        )
    })?;
    if !options.allow_outside_paths {
        let inside = dir
            .canonicalize()
            .map(|d| real.starts_with(d))
            .unwrap_or(false);
        if !inside {
            return Err((
                format!("shape file `{written}` lies outside the scene file's folder"),
                "copy the file next to the scene (or below it), or allow it: DEM_ALLOW_OUTSIDE_PATHS=1 (LoadOptions::allow_outside_paths)".to_string(),
            ));
        }
    }
    check_regular_file(&real, "shape file")
        .map_err(|(problem, fix)| (problem.replace(&real.display().to_string(), written), fix))?;
    Ok(real)
}

/// `path` must be a regular file of at most [`MAX_FILE_BYTES`] (`what`:
/// "scene file"). `Err((problem, fix))`.
pub fn check_regular_file(path: &Path, what: &str) -> Result<(), (String, String)> {
    let shown = path.display();
    let meta = std::fs::metadata(path).map_err(|e| {
        (
            format!("{what} `{shown}` cannot be read: {e}"),
            "check the path and that the file exists and is readable".to_string(),
        )
    })?;
    if !meta.is_file() {
        let kind = if meta.is_dir() {
            "a directory"
        } else {
            "not a regular file (a device, pipe or socket)"
        };
        return Err((
            format!("{what} `{shown}` is {kind}"),
            format!("give the path of the {what} itself"),
        ));
    }
    if meta.len() > MAX_FILE_BYTES {
        return Err((
            format!(
                "{what} `{shown}` has {} bytes, more than the {} MiB accepted",
                meta.len(),
                MAX_FILE_BYTES >> 20
            ),
            format!("simplify it below {} MiB", MAX_FILE_BYTES >> 20),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn durations_read_as_words() {
        assert_eq!(duration_in_words(42.0), "42 s");
        assert_eq!(duration_in_words(210.0), "3.5 min");
        assert_eq!(duration_in_words(2.0 * 86400.0), "2.0 days");
        assert!(duration_in_words(1e300).ends_with("years"));
    }

    #[test]
    fn run_length_counts_steps_and_refuses_the_endless() {
        // 3.6 s at 1e-5 s: 3.6e5 steps of 2000 particles, 7.2e8 particle-steps: 240 s.
        let r = check_run_length("end_time", 3.6, 1e-5, 2000).unwrap();
        assert_eq!(r.steps, 3.6e5);
        assert!((r.wall_time - 240.0).abs() < 1e-9);
        assert!(long_run_note(&r).is_none());
        let long = check_run_length("end_time", 3600.0, 1e-5, 2000).unwrap();
        assert!(long_run_note(&long).unwrap().contains("3.600e8 steps"));
        for (end, dt) in [(1e300, 1e-5), (4.0, 1e-30), (1.0, 1e-12 / 2.0)] {
            let e = check_run_length("end_time", end, dt, 2000).unwrap_err();
            assert!(e.problem.contains("steps"), "{e}");
            assert!(!e.problem.contains("0000000000"), "{e}");
        }
    }

    #[test]
    fn a_radius_must_be_a_size_dem_means() {
        assert!(check_radius("r", 0.004).is_ok());
        for r in [1e-300, 0.0, f64::NAN, 1e300, f64::INFINITY] {
            assert!(check_radius("r", r).is_err(), "{r}");
        }
        let region = Region {
            min: [0.0; 3],
            max: [0.1, 0.1, 0.2],
        };
        assert!(check_region_scale("p", "p.r", 0.004, &region, Some(0.0096)).is_ok());
        let e = check_region_scale("p", "p.r", 1e-8, &region, None).unwrap_err();
        assert_eq!(e.place, "p.r");
        let e = check_region_scale("p", "p.r", 1e-6, &region, Some(2.4e-6)).unwrap_err();
        assert_eq!(e.place, "p.region");
    }

    #[test]
    fn random_placement_is_refused_beyond_its_jamming_fraction() {
        // A 0.1 m cube holds 1e-3 m^3; 8 mm beads of 2.68e-7 m^3: 38.4 % is 1432 beads.
        let region = Region {
            min: [0.0; 3],
            max: [0.1; 3],
        };
        assert!(check_random_fraction("p", 1400, 0.004, &region).is_ok());
        let e = check_random_fraction("p", 1500, 0.004, &region).unwrap_err();
        assert_eq!(e.place, "p.count");
        assert!(
            e.problem.contains("40 %") && e.fix.contains("below 1432"),
            "{e}"
        );
        // A few particles may fill a small box beyond it: one bead in a cube of 8 mm.
        let cube = Region {
            min: [0.0; 3],
            max: [0.008; 3],
        };
        assert!(check_random_fraction("p", 1, 0.004, &cube).is_ok());
    }

    #[test]
    fn files_must_be_regular_small_and_inside() {
        let dir = std::env::temp_dir().join(format!("dem-core-limits-{}", std::process::id()));
        let inner = dir.join("scene");
        std::fs::create_dir_all(inner.join("sub")).unwrap();
        std::fs::write(inner.join("a.obj"), "v 0 0 0\n").unwrap();
        std::fs::write(dir.join("outside.obj"), "v 0 0 0\n").unwrap();
        let strict = LoadOptions::default();
        assert!(check_named_file(&inner, "a.obj", &strict).is_ok());
        let (problem, fix) = check_named_file(&inner, "../outside.obj", &strict).unwrap_err();
        assert!(problem.contains("outside the scene"), "{problem}");
        assert!(fix.contains("DEM_ALLOW_OUTSIDE_PATHS"), "{fix}");
        let loose = LoadOptions {
            allow_outside_paths: true,
            ..LoadOptions::default()
        };
        assert!(check_named_file(&inner, "../outside.obj", &loose).is_ok());
        let (problem, _) = check_named_file(&inner, "sub", &strict).unwrap_err();
        assert!(
            problem.contains("a directory") && problem.contains("`sub`"),
            "{problem}"
        );
        let (problem, _) = check_named_file(&inner, "none.obj", &strict).unwrap_err();
        assert!(problem.contains("none.obj"), "{problem}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
