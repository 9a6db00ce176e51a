//! Errors a user can act on: each names the file, the place in it, what is
//! wrong and what to change.

use std::fmt;

/// A number as a message shows it: plainly in the range people write
/// (`0.004`, `1600`), in exponent form outside it (`1e-300`, not Rust's `{}`
/// of 300 digits).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Num(pub f64);

impl fmt::Display for Num {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let v = self.0;
        let plain = v == 0.0 || !v.is_finite() || (1e-4..1e9).contains(&v.abs());
        match (plain, f.precision()) {
            (true, Some(p)) => write!(f, "{v:.p$}"),
            (true, None) => write!(f, "{v}"),
            (false, Some(p)) => write!(f, "{v:.p$e}"),
            (false, None) => write!(f, "{v:e}"),
        }
    }
}

/// A time as messages print it, s: to the microsecond with trailing zeros
/// dropped (0.18, 0.179946, 1.2), in exponent form below 1e-4 s; a run's
/// clock (steps times the step) would otherwise print 17 digits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Secs(pub f64);

impl fmt::Display for Secs {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let t = self.0;
        if t != 0.0 && t.is_finite() && t.abs() < 1e-4 {
            return write!(f, "{t:.3e}");
        }
        let fixed = format!("{t:.6}");
        let trimmed = if fixed.contains('.') {
            fixed.trim_end_matches('0').trim_end_matches('.')
        } else {
            &fixed
        };
        f.write_str(if trimmed == "-0" { "0" } else { trimmed })
    }
}

/// A scene that cannot be run as written.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneError {
    /// The scene file (or "embedded scene").
    pub file: String,
    /// Where in the file: "line 12, column 5" or a path such as `materials[0].density`.
    pub place: String,
    pub problem: String,
    pub fix: String,
}

impl SceneError {
    /// The error with the load's warnings so far added to its problem (a
    /// unit slip that explains it: a mesh in millimetres).
    pub fn noting(mut self, warnings: &[String]) -> Self {
        for w in warnings {
            self.problem.push_str(&format!("; note: {w}"));
        }
        self
    }

    pub fn new(
        place: impl Into<String>,
        problem: impl Into<String>,
        fix: impl Into<String>,
    ) -> Self {
        Self {
            file: String::new(),
            place: place.into(),
            problem: problem.into(),
            fix: fix.into(),
        }
    }

    pub fn in_file(mut self, file: &str) -> Self {
        self.file = file.to_string();
        self
    }
}

impl fmt::Display for SceneError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        // An error of no file (a folder, a scene built in code) starts at its place.
        if !self.file.is_empty() {
            write!(f, "{}: ", self.file)?;
        }
        write!(f, "{}: {}\n  fix: {}", self.place, self.problem, self.fix)
    }
}

impl std::error::Error for SceneError {}

/// Why a backend could not start: the scene asks for what this backend cannot
/// do (a [`SceneError`], with the place and the fix), or the machine does not
/// give the backend what it needs whatever the scene (threads, a device).
#[derive(Clone, Debug, PartialEq)]
pub enum StartError {
    Scene(SceneError),
    Machine(MachineError),
}

/// A resource of the machine that a backend could not have.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct MachineError {
    /// What was asked for: "a pool of 64 threads", "the adapter llvmpipe".
    pub resource: String,
    pub problem: String,
    pub fix: String,
}

impl fmt::Display for MachineError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}: {}\n  fix: {}",
            self.resource, self.problem, self.fix
        )
    }
}

impl std::error::Error for MachineError {}

impl fmt::Display for StartError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            StartError::Scene(e) => e.fmt(f),
            StartError::Machine(e) => e.fmt(f),
        }
    }
}

impl std::error::Error for StartError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            StartError::Scene(e) => Some(e),
            StartError::Machine(e) => Some(e),
        }
    }
}

impl From<SceneError> for StartError {
    fn from(e: SceneError) -> Self {
        StartError::Scene(e)
    }
}

/// A run that had to stop: the numerics ran away.
#[derive(Clone, Debug, PartialEq)]
pub struct RunError {
    pub time: f64,
    pub step: u64,
    pub problem: String,
    pub fix: String,
}

impl fmt::Display for RunError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "run stopped at t = {:.6} s (step {}): {}\n  fix: {}",
            self.time, self.step, self.problem, self.fix
        )
    }
}

impl std::error::Error for RunError {}

/// What a particle overlaps too deeply: another particle (by id) or a wall (by name).
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Partner {
    Particle(u32),
    Wall(String),
}

/// The run errors every backend raises, worded once.
impl RunError {
    /// A particle's position or velocity is no longer finite.
    pub fn non_finite(time: f64, step: u64, id: u32, time_step: f64) -> Self {
        RunError {
            time,
            step,
            problem: format!("particle {id} has a non-finite position or velocity"),
            fix: format!("the integration blew up: lower time_step (now {time_step:e} s)"),
        }
    }

    /// An overlap beyond `limits.max_overlap` between particle `id` and `partner`.
    pub fn overlap(
        time: f64,
        step: u64,
        id: u32,
        partner: &Partner,
        ratio: f64,
        limit: f64,
        time_step: f64,
    ) -> Self {
        let with = match partner {
            Partner::Particle(b) => format!("particles {id} and {b}"),
            Partner::Wall(name) => format!("particle {id} and wall {name}"),
        };
        RunError {
            time,
            step,
            problem: format!("the overlap of {with} reached {:.1} % of the radius (limit {:.1} %)", 100.0 * ratio, 100.0 * limit),
            fix: format!("the contact is too soft for the loads or the step too coarse: raise the stiffness, or lower time_step (now {time_step:e} s); or raise limits.max_overlap if this is intended"),
        }
    }

    /// Mechanical energy rose by `rise` J above its start, `scale` the scene's energy scale.
    pub fn energy_growth(time: f64, step: u64, rise: f64, scale: f64, time_step: f64) -> Self {
        RunError {
            time,
            step,
            problem: format!("mechanical energy rose by {rise:.3e} J above its start ({:.1} % of the scene's energy scale {scale:.3e} J): the integration is unstable", 100.0 * rise / scale),
            fix: format!("lower time_step (now {time_step:e} s) to a tenth of the contact time or less"),
        }
    }
}

/// The run-time guards a scene can turn into warnings (`limits.on_breach: Warn`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum Guard {
    /// A particle left the domain (`Guards::domain`).
    LeftDomain,
    /// A particle moved faster than the scene's energy allows.
    TooFast,
}

/// A guard that tripped in a run told to go on: recorded once per kind.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RunWarning {
    pub guard: Guard,
    pub time: f64,
    pub step: u64,
    pub problem: String,
    pub fix: String,
}

impl RunWarning {
    /// The warning of a guard's error, when the scene says go on.
    pub fn of(guard: Guard, e: RunError) -> Self {
        RunWarning {
            guard,
            time: e.time,
            step: e.step,
            problem: e.problem,
            fix: e.fix,
        }
    }
}

impl fmt::Display for RunWarning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "warning at t = {:.6} s (step {}): {} (the run goes on: limits.on_breach is Warn; recorded once)\n  fix: {}",
            self.time, self.step, self.problem, self.fix
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_scene_error_names_its_file_only_when_it_has_one() {
        let e = SceneError::new("out/x", "holds no checkpoint", "give a run's folder");
        assert_eq!(
            e.to_string(),
            "out/x: holds no checkpoint\n  fix: give a run's folder"
        );
        let e = e.in_file("a.ron");
        assert!(
            e.to_string()
                .starts_with("a.ron: out/x: holds no checkpoint"),
            "{e}"
        );
    }
}
