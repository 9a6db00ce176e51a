//! The Pareto front of (cost, error) points: those no other point beats in
//! both, i.e. the settings worth choosing for some accuracy.

/// Whether `a` dominates `b`: no worse in both, better in one.
pub fn dominates(a: (f64, f64), b: (f64, f64)) -> bool {
    a.0 <= b.0 && a.1 <= b.1 && (a.0 < b.0 || a.1 < b.1)
}

/// For each point, whether it is on the front. A point with a non-finite
/// cost or error is never on it (and dominates nothing).
pub fn on_front(points: &[(f64, f64)]) -> Vec<bool> {
    let finite = |p: &(f64, f64)| p.0.is_finite() && p.1.is_finite();
    points
        .iter()
        .map(|p| finite(p) && !points.iter().any(|q| finite(q) && dominates(*q, *p)))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_front_holds_exactly_the_undominated_points() {
        // (1, 5) and (3, 1) trade cost for error; (2, 2) is between them;
        // (4, 4) is beaten by (2, 2), (3, 1) by nothing, NaN is never on it.
        let pts = [
            (1.0, 5.0),
            (2.0, 2.0),
            (3.0, 1.0),
            (4.0, 4.0),
            (f64::NAN, 0.0),
        ];
        assert_eq!(on_front(&pts), [true, true, true, false, false]);
    }

    #[test]
    fn equal_points_are_both_on_the_front() {
        // Neither beats the other in either coordinate.
        assert_eq!(on_front(&[(1.0, 1.0), (1.0, 1.0)]), [true, true]);
        // Same cost, larger error: dominated.
        assert_eq!(on_front(&[(1.0, 1.0), (1.0, 2.0)]), [true, false]);
    }
}
