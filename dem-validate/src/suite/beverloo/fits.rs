//! The fits of Beverloo's law: a straight line by least squares, the law's
//! constant and k at a fixed exponent, and the exponent fitted with k fixed or
//! free, each with its standard error.

/// An ordinary least-squares line y = intercept + slope x with standard errors.
#[derive(Clone, Copy, Debug)]
pub struct Line {
    pub slope: f64,
    pub intercept: f64,
    pub se_slope: f64,
    pub se_intercept: f64,
    /// Covariance of slope and intercept.
    pub cov: f64,
}

pub fn line_fit(pts: &[(f64, f64)]) -> Option<Line> {
    let n = pts.len();
    if n < 2 {
        return None;
    }
    let nf = n as f64;
    let mx = pts.iter().map(|p| p.0).sum::<f64>() / nf;
    let my = pts.iter().map(|p| p.1).sum::<f64>() / nf;
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    if sxx <= 0.0 {
        return None;
    }
    let slope = sxy / sxx;
    let intercept = my - slope * mx;
    let s2 = if n > 2 {
        pts.iter()
            .map(|p| (p.1 - intercept - slope * p.0).powi(2))
            .sum::<f64>()
            / (nf - 2.0)
    } else {
        0.0
    };
    let var_slope = s2 / sxx;
    Some(Line {
        slope,
        intercept,
        se_slope: var_slope.sqrt(),
        se_intercept: (s2 * (1.0 / nf + mx * mx / sxx)).sqrt(),
        cov: -mx * var_slope,
    })
}

/// Beverloo with a fixed exponent n: W^(1/n) = a (D - k d), fitted as a
/// line in D. `scale` is what multiplies (D - k d)^n besides the constant
/// (rho_b L sqrt(g) for a slot, rho_b sqrt(g) for an orifice).
#[derive(Clone, Copy, Debug)]
pub struct BeverlooFit {
    pub constant: f64,
    pub se_constant: f64,
    pub k: f64,
    pub se_k: f64,
    pub line: Line,
}

/// `pts` are (outlet size m, rate kg/s).
pub fn beverloo_fit(pts: &[(f64, f64)], n: f64, scale: f64, d: f64) -> Option<BeverlooFit> {
    let lin: Vec<(f64, f64)> = pts.iter().map(|&(x, w)| (x, w.powf(1.0 / n))).collect();
    let line = line_fit(&lin)?;
    let (a, b) = (line.slope, line.intercept);
    if a <= 0.0 {
        return None;
    }
    let k = -b / (a * d);
    let (dk_da, dk_db) = (b / (a * a * d), -1.0 / (a * d));
    let var_k = dk_da * dk_da * line.se_slope.powi(2)
        + dk_db * dk_db * line.se_intercept.powi(2)
        + 2.0 * dk_da * dk_db * line.cov;
    Some(BeverlooFit {
        constant: a.powf(n) / scale,
        se_constant: n * a.powf(n - 1.0) * line.se_slope / scale,
        k,
        se_k: var_k.max(0.0).sqrt(),
        line,
    })
}

/// The free exponent: ln W = ln A + n ln(D - k d) with k given (from the
/// fixed-exponent fit); the uncertainty of k is carried by refitting at
/// k +- se_k and adding half the change of n in quadrature.
pub fn free_exponent(pts: &[(f64, f64)], k: f64, se_k: f64, d: f64) -> Option<(f64, f64)> {
    let fit = |k: f64| -> Option<Line> {
        let lg: Option<Vec<(f64, f64)>> = pts
            .iter()
            .map(|&(x, w)| (x - k * d > 0.0 && w > 0.0).then(|| ((x - k * d).ln(), w.ln())))
            .collect();
        line_fit(&lg?)
    };
    let centre = fit(k)?;
    let spread = match (fit(k + se_k), fit(k - se_k)) {
        (Some(a), Some(b)) => 0.5 * (a.slope - b.slope).abs(),
        _ => 0.0,
    };
    Some((
        centre.slope,
        (centre.se_slope.powi(2) + spread.powi(2)).sqrt(),
    ))
}

/// The exponent with k fitted too: ln W = ln A + n ln(D - k d), k chosen to
/// minimise the residual of that line (golden section over 0 <= k < the
/// smallest D / d). The uncertainty adds, to the line's standard error of n,
/// half the range of n over the k whose residual sum of squares is within
/// RSS_min (1 + 1 / (N - 3)) (a one-standard-error profile). Returns (n, se_n, k).
pub fn joint_exponent(pts: &[(f64, f64)], d: f64) -> Option<(f64, f64, f64)> {
    if pts.len() < 4 {
        return None;
    }
    let line_at = |k: f64| -> Option<Line> {
        let lg: Option<Vec<(f64, f64)>> = pts
            .iter()
            .map(|&(x, w)| (x - k * d > 0.0 && w > 0.0).then(|| ((x - k * d).ln(), w.ln())))
            .collect();
        line_fit(&lg?)
    };
    let rss = |k: f64| -> f64 {
        line_at(k).map_or(f64::INFINITY, |l| {
            pts.iter()
                .map(|&(x, w)| (w.ln() - l.intercept - l.slope * (x - k * d).ln()).powi(2))
                .sum()
        })
    };
    let k_max = pts.iter().map(|p| p.0).fold(f64::INFINITY, f64::min) / d - 0.05;
    let (mut a, mut b) = (0.0, k_max.max(0.0));
    let g = 0.5 * (5f64.sqrt() - 1.0);
    for _ in 0..100 {
        let (c, e) = (b - g * (b - a), a + g * (b - a));
        if rss(c) < rss(e) {
            b = e;
        } else {
            a = c;
        }
    }
    let k = 0.5 * (a + b);
    let best = line_at(k)?;
    let limit = rss(k) * (1.0 + 1.0 / (pts.len() as f64 - 3.0));
    let (mut lo, mut hi) = (best.slope, best.slope);
    for i in 0..=400 {
        let kk = k_max.max(0.0) * i as f64 / 400.0;
        if rss(kk) <= limit {
            if let Some(l) = line_at(kk) {
                lo = lo.min(l.slope);
                hi = hi.max(l.slope);
            }
        }
    }
    let profile = 0.5 * (hi - lo);
    Some((
        best.slope,
        (best.se_slope.powi(2) + profile.powi(2)).sqrt(),
        k,
    ))
}

#[cfg(test)]
mod tests {
    use super::super::G;
    use super::*;

    #[test]
    fn the_fit_recovers_a_known_law() {
        let (c, k, d) = (1.1, 1.4, 0.01);
        let scale = 650.0 * 0.05 * G.sqrt();
        for (n, cc) in [(1.5, c), (2.5, 0.58)] {
            let pts: Vec<(f64, f64)> = [3.0, 4.5, 6.0, 8.5, 12.0]
                .iter()
                .map(|&s: &f64| (s * d, cc * scale * (s * d - k * d).powf(n)))
                .collect();
            let f = beverloo_fit(&pts, n, scale, d).unwrap();
            assert!((f.constant - cc).abs() < 1e-9 * cc, "{f:?}");
            assert!((f.k - k).abs() < 1e-9, "{f:?}");
            assert!(f.se_k < 1e-9 && f.se_constant < 1e-9);
            let (n_fit, se) = free_exponent(&pts, f.k, f.se_k, d).unwrap();
            assert!((n_fit - n).abs() < 1e-9 && se < 1e-9);
            let (n_joint, _, k_joint) = joint_exponent(&pts, d).unwrap();
            assert!(
                (n_joint - n).abs() < 1e-4 && (k_joint - k).abs() < 1e-3,
                "{n_joint} {k_joint}"
            );
        }
    }

    #[test]
    fn the_fit_gives_honest_errors_with_noise() {
        // 2 % noise, alternating: the errors are of that order, the truth is inside 3 se.
        let (c, k, d, n) = (0.58, 1.5, 0.01, 2.5);
        let pts: Vec<(f64, f64)> = [4.0, 5.0, 6.5, 8.0, 10.0]
            .iter()
            .enumerate()
            .map(|(i, &s): (usize, &f64)| {
                let noise = if i % 2 == 0 { 1.02 } else { 0.98 };
                (s * d, noise * c * (s * d - k * d).powf(n))
            })
            .collect();
        let f = beverloo_fit(&pts, n, 1.0, d).unwrap();
        assert!(f.se_k > 0.0 && (f.k - k).abs() < 3.0 * f.se_k, "{f:?}");
        assert!((f.constant - c).abs() < 3.0 * f.se_constant, "{f:?}");
        let (n_fit, se) = free_exponent(&pts, f.k, f.se_k, d).unwrap();
        assert!(se > 0.0 && (n_fit - n).abs() < 3.0 * se, "{n_fit} +- {se}");
        let (n_joint, se_joint, k_joint) = joint_exponent(&pts, d).unwrap();
        assert!(
            (n_joint - n).abs() < 3.0 * se_joint && (k_joint - k).abs() < 1.0,
            "{n_joint} +- {se_joint}, k {k_joint}"
        );
    }
}
