//! Coarse graining (Goldhirsch 2010; Weinhart, Thornton, Luding & Bokhove,
//! Granular Matter 14, 2012, as MercuryDPM does it): each particle's mass,
//! volume and momentum smoothed by a Gaussian kernel of standard deviation
//! w, cut off at 3 w and normalised over its ball, so that the fields are
//! continuous and their integrals are the particles' sums:
//!
//! - density rho = sum m_i phi(x - x_i), solid fraction nu = sum V_i phi;
//! - velocity V = j / rho with j = sum m_i v_i phi;
//! - kinetic stress sigma_k = sum m_i v'_i v'_i phi, v' = v_i - V(x);
//! - contact stress sigma_c = sum over contacts of f_ij (x) r_ij times the
//!   kernel's mean along the branch vector r_ij = x_i - x_j (a wall contact:
//!   from the contact point c to x_i), f_ij the force on i: the integral of
//!   sigma_c over space is the contacts' virial sum f r exactly.
//!
//! Stresses are compressive positive (the soil mechanics sign: a bed under
//! gravity has sigma_zz of about rho_b g times its depth). The kernel's mean
//! along a branch is the 4-point Gauss-Legendre rule, exact for the cubic
//! part of phi along it: a branch is a diameter or less, at most 1/w of the
//! kernel's scale, where the rule's error is below 1e-4 of phi for w >= d/2.

use nalgebra::{Matrix3, Vector3};

/// The fraction of a 3-D Gaussian's mass within 3 standard deviations:
/// erf(3/sqrt 2) - sqrt(2/pi) 3 exp(-9/2).
pub const WITHIN_CUTOFF: f64 = 0.970_709_7;
/// The kernel is cut off at this many widths.
pub const CUTOFF: f64 = 3.0;

/// A grid of nodes `origin + cell (i, j, k)`, x fastest.
#[derive(Clone, Debug, PartialEq)]
pub struct Grid {
    pub origin: Vector3<f64>,
    pub cell: f64,
    pub dims: [usize; 3],
}

impl Grid {
    pub fn nodes(&self) -> usize {
        self.dims.iter().product()
    }

    fn index(&self, i: [usize; 3]) -> usize {
        i[0] + self.dims[0] * (i[1] + self.dims[1] * i[2])
    }

    pub fn node(&self, n: usize) -> Vector3<f64> {
        let (i, j, k) = (
            n % self.dims[0],
            (n / self.dims[0]) % self.dims[1],
            n / (self.dims[0] * self.dims[1]),
        );
        self.origin + Vector3::new(i as f64, j as f64, k as f64) * self.cell
    }

    /// Calls `f(node index, node)` for every node within `reach` of `p`.
    fn near(&self, p: &Vector3<f64>, reach: f64, mut f: impl FnMut(usize, Vector3<f64>)) {
        let mut lo = [0usize; 3];
        let mut hi = [0usize; 3];
        for a in 0..3 {
            let from = ((p[a] - reach - self.origin[a]) / self.cell).ceil();
            let to = ((p[a] + reach - self.origin[a]) / self.cell).floor();
            if to < 0.0 || from > (self.dims[a] - 1) as f64 {
                return;
            }
            lo[a] = from.max(0.0) as usize;
            hi[a] = (to as usize).min(self.dims[a] - 1);
        }
        for k in lo[2]..=hi[2] {
            for j in lo[1]..=hi[1] {
                for i in lo[0]..=hi[0] {
                    let n = self.index([i, j, k]);
                    f(n, self.node(n));
                }
            }
        }
    }
}

/// The Gaussian kernel of width `w`, cut off and normalised.
#[derive(Clone, Copy, Debug)]
pub struct Kernel {
    pub width: f64,
    norm: f64,
}

impl Kernel {
    pub fn new(width: f64) -> Kernel {
        let norm = 1.0 / ((2.0 * std::f64::consts::PI).powf(1.5) * width.powi(3) * WITHIN_CUTOFF);
        Kernel { width, norm }
    }

    pub fn reach(&self) -> f64 {
        CUTOFF * self.width
    }

    /// phi(r), per m^3.
    pub fn at(&self, r2: f64) -> f64 {
        let w2 = self.width * self.width;
        if r2 > CUTOFF * CUTOFF * w2 {
            0.0
        } else {
            self.norm * (-0.5 * r2 / w2).exp()
        }
    }
}

/// One particle as the fields see it.
pub struct Body {
    pub position: Vector3<f64>,
    pub velocity: Vector3<f64>,
    pub mass: f64,
    pub volume: f64,
}

/// One contact's force on particle i at x_i from a partner at (or a wall
/// contact point) x_j: the branch runs from x_i to x_j.
pub struct Branch {
    pub from: Vector3<f64>,
    pub to: Vector3<f64>,
    pub force: Vector3<f64>,
}

/// The fields at every node.
pub struct Fields {
    pub solid_fraction: Vec<f64>,
    pub density: Vec<f64>,
    pub velocity: Vec<Vector3<f64>>,
    pub kinetic_stress: Vec<Matrix3<f64>>,
    /// `None` where the backend gave no contact forces.
    pub contact_stress: Option<Vec<Matrix3<f64>>>,
}

/// Gauss-Legendre on [0, 1], 4 points: (abscissa, weight).
const GAUSS4: [(f64, f64); 4] = [
    (0.069_431_844_202_973_7, 0.173_927_422_568_726_9),
    (0.330_009_478_207_571_9, 0.326_072_577_431_273_1),
    (0.669_990_521_792_428_1, 0.326_072_577_431_273_1),
    (0.930_568_155_797_026_3, 0.173_927_422_568_726_9),
];

/// The fields of `bodies` (and of `contacts`, if given) on `grid`.
pub fn coarse_grain(
    grid: &Grid,
    kernel: &Kernel,
    bodies: &[Body],
    contacts: Option<&[Branch]>,
) -> Fields {
    let n = grid.nodes();
    let reach = kernel.reach();
    let mut nu = vec![0.0; n];
    let mut rho = vec![0.0; n];
    let mut j = vec![Vector3::zeros(); n];
    let mut mvv = vec![Matrix3::zeros(); n];
    for b in bodies {
        let outer = b.velocity * b.velocity.transpose() * b.mass;
        grid.near(&b.position, reach, |k, x| {
            let phi = kernel.at((x - b.position).norm_squared());
            nu[k] += b.volume * phi;
            rho[k] += b.mass * phi;
            j[k] += b.velocity * (b.mass * phi);
            mvv[k] += outer * phi;
        });
    }
    let velocity: Vec<Vector3<f64>> = (0..n)
        .map(|k| {
            if rho[k] > 0.0 {
                j[k] / rho[k]
            } else {
                Vector3::zeros()
            }
        })
        .collect();
    let kinetic_stress = (0..n)
        .map(|k| mvv[k] - velocity[k] * velocity[k].transpose() * rho[k])
        .collect();
    let contact_stress = contacts.map(|list| {
        let mut s = vec![Matrix3::zeros(); n];
        for c in list {
            let r = c.from - c.to;
            let fr = c.force * r.transpose();
            for (t, w) in GAUSS4 {
                let at = c.from - r * t;
                grid.near(&at, reach, |k, x| {
                    s[k] += fr * (w * kernel.at((x - at).norm_squared()));
                });
            }
        }
        s
    });
    Fields {
        solid_fraction: nu,
        density: rho,
        velocity,
        kinetic_stress,
        contact_stress,
    }
}

/// The coarse-grained velocity at `points` (the same kernel, no grid): where
/// the particles' mass density there is zero, `None`.
pub fn velocity_at(
    kernel: &Kernel,
    bodies: &[Body],
    points: &[Vector3<f64>],
) -> Vec<Option<Vector3<f64>>> {
    points
        .iter()
        .map(|x| {
            let (mut rho, mut j) = (0.0, Vector3::zeros());
            for b in bodies {
                let phi = kernel.at((x - b.position).norm_squared());
                rho += b.mass * phi;
                j += b.velocity * (b.mass * phi);
            }
            (rho > 0.0).then(|| j / rho)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(half: f64, cell: f64) -> Grid {
        let m = (2.0 * half / cell).round() as usize + 1;
        Grid {
            origin: Vector3::repeat(-half),
            cell,
            dims: [m; 3],
        }
    }

    /// The grid's sum of a function that jumps by `jump` on a sphere of
    /// radius `r` errs by at most the shell the cells straddle: the jump
    /// times 4 pi r^2 times the cell's diagonal. The cut-off kernel jumps by
    /// phi(3 w) = e^(-9/2) of its peak there.
    fn cutoff_error(k: &Kernel, cell: f64) -> f64 {
        let r = k.reach();
        k.at(0.0)
            * (-0.5 * CUTOFF * CUTOFF).exp()
            * 4.0
            * std::f64::consts::PI
            * r
            * r
            * cell
            * 3f64.sqrt()
    }

    /// The kernel integrates to 1 over space: the grid's sum times its cell
    /// volume, within the cut-off's error.
    #[test]
    fn the_kernel_is_normalised() {
        let k = Kernel::new(0.01);
        let g = grid(0.04, 0.002);
        let total: f64 = (0..g.nodes())
            .map(|n| k.at(g.node(n).norm_squared()))
            .sum::<f64>()
            * g.cell.powi(3);
        let bound = cutoff_error(&k, g.cell);
        assert!((total - 1.0).abs() < bound, "{total} (bound {bound})");
        // A finer grid comes closer: the error is the cut-off's, not the normalisation's.
        let fine = grid(0.04, 0.001);
        let finer: f64 = (0..fine.nodes())
            .map(|n| k.at(fine.node(n).norm_squared()))
            .sum::<f64>()
            * fine.cell.powi(3);
        assert!(
            (finer - 1.0).abs() < (total - 1.0).abs(),
            "{finer} against {total}"
        );
    }

    /// A body's mass and momentum integrate back to themselves, and a single
    /// contact's stress integrates to its virial f r (Weinhart et al.'s
    /// identity), whatever the kernel's width against the branch.
    #[test]
    fn integrals_are_the_particles_sums() {
        let k = Kernel::new(0.006);
        let g = grid(0.05, 0.0015);
        let v = Vector3::new(0.1, -0.2, 0.3);
        let body = |x: f64| Body {
            position: Vector3::new(x, 0.001, -0.002),
            velocity: v,
            mass: 2.0,
            volume: 1e-6,
        };
        let bodies = [body(-0.004), body(0.004)];
        let f = Vector3::new(3.0, 0.5, -1.0);
        let branch = Branch {
            from: bodies[0].position,
            to: bodies[1].position,
            force: f,
        };
        let out = coarse_grain(&g, &k, &bodies, Some(std::slice::from_ref(&branch)));
        let dv = g.cell.powi(3);
        let e = cutoff_error(&k, g.cell);
        let mass: f64 = out.density.iter().sum::<f64>() * dv;
        assert!((mass - 4.0).abs() < 4.0 * e, "{mass}");
        let p: Vector3<f64> = (0..g.nodes())
            .map(|n| out.velocity[n] * out.density[n])
            .sum::<Vector3<f64>>()
            * dv;
        assert!((p - v * 4.0).norm() < 4.0 * v.norm() * e, "{p}");
        let s: Matrix3<f64> = out.contact_stress.unwrap().iter().sum::<Matrix3<f64>>() * dv;
        let want = f * (branch.from - branch.to).transpose();
        assert!((s - want).norm() < e * want.norm(), "{s} {want}");
        // Two bodies of one velocity: no velocity fluctuation, no kinetic stress.
        let ks: f64 = out
            .kinetic_stress
            .iter()
            .map(|m| m.norm())
            .fold(0.0, f64::max);
        assert!(ks < 1e-9, "{ks}");
    }
}
