//! Errors a user can act on: each names the file, the place in it, what is
//! wrong and what to change.

use std::fmt;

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
        write!(
            f,
            "{}: {}: {}\n  fix: {}",
            self.file, self.place, self.problem, self.fix
        )
    }
}

impl std::error::Error for SceneError {}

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
