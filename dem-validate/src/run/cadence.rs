//! When something recurs every so many seconds of simulated time (the
//! discharge curve, trajectories, ParaView frames, wall loads, checkpoints):
//! at the steps nearest k x interval, k = 1, 2, ..., so that the k-th sample
//! lies within half a step of k x interval however the step divides it (a
//! whole number of steps per interval drifts: 0.299911 s for the 30th of
//! 0.01 s at 7.362e-6 s a step). A pure function of the step number, so that
//! a resumed run samples at the same steps as one that never stopped.

/// Samples every `interval` s at a step of `dt` s.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cadence {
    /// Steps per interval (at least one: an interval shorter than a step
    /// samples every step).
    per: f64,
}

impl Cadence {
    pub fn new(interval: f64, dt: f64) -> Cadence {
        Cadence {
            per: (interval / dt).max(1.0),
        }
    }

    /// The step of the k-th sample.
    fn step_of(&self, k: u64) -> u64 {
        (k as f64 * self.per).round() as u64
    }

    /// Whether a sample falls on `step` (step 0 is the start, always one).
    pub fn due(&self, step: u64) -> bool {
        let k = (step as f64 / self.per).round() as u64;
        self.step_of(k) == step
    }

    /// The first sample after `step`.
    pub fn next_after(&self, step: u64) -> u64 {
        let mut k = (step as f64 / self.per).floor() as u64;
        while self.step_of(k) <= step {
            k += 1;
        }
        self.step_of(k)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// At 7.362e-6 s a step, 0.01 s is 1358.3 steps: the 30th sample is at
    /// step 40750 (0.299999 s), where a whole 1358 steps per sample gives
    /// 40740 (0.299928 s). Every sample is due, the steps between are not,
    /// and `next_after` walks the samples in order.
    #[test]
    fn samples_fall_within_half_a_step_of_the_interval() {
        let dt = 7.362e-6;
        let c = Cadence::new(0.01, dt);
        let mut step = 0;
        for k in 1..=1000u64 {
            let next = c.next_after(step);
            assert!(((next as f64 * dt) - k as f64 * 0.01).abs() <= 0.5 * dt + 1e-15);
            assert!(c.due(next));
            assert!((step + 1..next).all(|s| !c.due(s)));
            step = next;
        }
        assert_eq!(Cadence::new(0.01, dt).next_after(40740), 40750);
        assert!(c.due(0));
    }

    #[test]
    fn an_interval_shorter_than_a_step_samples_every_step() {
        let c = Cadence::new(1e-7, 1e-5);
        assert!((0..100).all(|s| c.due(s) && c.next_after(s) == s + 1));
    }

    #[test]
    fn a_whole_number_of_steps_is_every_nth_step() {
        let c = Cadence::new(0.01, 1e-5);
        assert!(c.due(1000) && c.due(2000) && !c.due(1500));
        assert_eq!(c.next_after(1000), 2000);
        assert_eq!(c.next_after(999), 1000);
    }
}
