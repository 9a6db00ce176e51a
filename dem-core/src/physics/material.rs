//! Materials as a scene gives them, and the coefficients of each contact pair
//! derived from them (docs/PHYSICS.md, "Coefficients").

use crate::physics::contact_law::NormalModel;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// How a material sets the normal spring.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Stiffness {
    /// K_n in N/m, the same for every pair.
    Normal(f64),
    /// The binary contact time t_c in s: K_n then follows from each pair's
    /// effective mass, K_n = m_eff (pi^2 + ln(e)^2) / t_c^2, so every pair
    /// takes the same time whatever its masses.
    ContactTime(f64),
}

/// A particle material (SI units: kg/m^3, N/m, s).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Material {
    pub name: String,
    /// kg/m^3.
    pub density: f64,
    /// Coefficient of restitution of a binary normal impact, in (0, 1].
    pub restitution: f64,
    /// Sliding friction coefficient against other particles.
    pub friction: f64,
    /// Sliding friction coefficient against walls.
    pub wall_friction: f64,
    pub stiffness: Stiffness,
    /// K_n against walls in N/m, with `Normal` stiffness only (as LIGGGHTS,
    /// whose Hooke K_n differs for the particle-wall pair); `None`: the
    /// material's own `Normal` K_n.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wall_stiffness: Option<f64>,
    /// Rolling resistance coefficient (dimensionless); used only when the
    /// scene's contact model turns rolling resistance on.
    #[serde(default)]
    pub rolling_friction: f64,
}

impl Material {
    /// The lab hopper's bead, named "bead" (docs/reference/lab-hopper.md):
    /// 1600 kg/m^3, K_n = 3.2e5 N/m, with the restitution `e` and the friction
    /// `mu` against particles and walls alike, no rolling friction. The
    /// scenes built in code (tests, benches, the suite) start from it.
    pub fn bead(e: f64, mu: f64) -> Material {
        Material {
            name: "bead".into(),
            density: 1600.0,
            restitution: e,
            friction: mu,
            wall_friction: mu,
            stiffness: Stiffness::Normal(3.2e5),
            wall_stiffness: None,
            rolling_friction: 0.0,
        }
    }
}

/// The normal spring of a pair, before the pair's effective mass is known.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PairStiffness {
    Fixed(f64),
    /// K_n = factor * m_eff.
    PerEffectiveMass(f64),
}

/// Everything the force law needs about a pair of materials (or a material
/// and a wall), computed once when a scene is loaded.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PairCoefficients {
    pub stiffness: PairStiffness,
    /// Damping ratio z = -ln e / sqrt(pi^2 + ln^2 e).
    pub damping_ratio: f64,
    pub friction: f64,
    pub rolling_friction: f64,
}

impl PairCoefficients {
    pub fn normal_stiffness(&self, m_eff: f64) -> f64 {
        match self.stiffness {
            PairStiffness::Fixed(k) => k,
            PairStiffness::PerEffectiveMass(f) => f * m_eff,
        }
    }
}

/// The damping ratio that gives restitution `e` for the linear spring-dashpot.
pub fn damping_ratio(e: f64) -> f64 {
    let l = e.ln();
    -l / (PI * PI + l * l).sqrt()
}

/// The damping ratio z = C_n / (2 sqrt(K_n m_eff)) that gives restitution `e`
/// under the normal law `normal`.
pub fn damping_ratio_for(normal: NormalModel, e: f64) -> f64 {
    match normal {
        NormalModel::Linear => damping_ratio(e),
        NormalModel::ClampedLinear => clamped_damping_ratio(e),
    }
}

/// The end of a contact of the clamped law, in units of 1 / w0, for damping
/// ratio `z` (docs/PHYSICS.md, "The clamped normal force"): the force
/// K delta + C d(delta)/dt vanishes at
/// - z < 1: w t_e = pi - atan2(2 z w, w^2 - z^2), w = sqrt(1 - z^2) (this is
///   (pi - atan(2 z w / (w^2 - z^2))) / w below z = 1/sqrt(2) and
///   atan(2 z w / (z^2 - w^2)) / w above);
/// - z >= 1 (overdamped, roots r1,2 = z -+ sqrt(z^2 - 1)): t_e = 2 ln(r2 / r1) / (r2 - r1).
pub fn clamped_contact_time_w0(z: f64) -> f64 {
    if z < 1.0 {
        let w = (1.0 - z * z).sqrt();
        (PI - (2.0 * z * w).atan2(w * w - z * z)) / w
    } else {
        let s = (z * z - 1.0).sqrt();
        let (r1, r2) = (z - s, z + s);
        if s == 0.0 {
            2.0
        } else {
            2.0 * (r2 / r1).ln() / (r2 - r1)
        }
    }
}

/// The restitution of the clamped law with damping ratio `z`: the speed where the
/// force vanishes over the impact speed, exp(-z w0 t_e) for z < 1 (there
/// d(delta)/dt = -v0 exp(-z w0 t_e) exactly), (r1 / r2) exp(-r1 w0 t_e) for z >= 1.
pub fn clamped_restitution(z: f64) -> f64 {
    let t = clamped_contact_time_w0(z);
    if z < 1.0 {
        (-z * t).exp()
    } else {
        let s = (z * z - 1.0).sqrt();
        let (r1, r2) = (z - s, z + s);
        r1 / r2 * (-r1 * t).exp()
    }
}

/// The damping ratio that gives restitution `e` for the clamped law, by
/// bisection (the restitution falls monotonically from 1 at z = 0 to 0 as z
/// grows); to the last bit of z.
pub fn clamped_damping_ratio(e: f64) -> f64 {
    if e >= 1.0 {
        return 0.0;
    }
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    while clamped_restitution(hi) > e && hi < 1e12 {
        hi *= 2.0;
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if clamped_restitution(mid) > e {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// C_n = 2 z sqrt(K_n m_eff).
pub fn damping_coefficient(kn: f64, m_eff: f64, damping_ratio: f64) -> f64 {
    2.0 * damping_ratio * (kn * m_eff).sqrt()
}

/// K_n that makes a binary contact of effective mass `m_eff` last `tc`.
pub fn stiffness_from_contact_time(m_eff: f64, e: f64, tc: f64) -> f64 {
    let l = e.ln();
    m_eff * (PI * PI + l * l) / (tc * tc)
}

/// K_n that makes a binary contact of effective mass `m_eff` last `tc` under
/// the normal law `normal` (the linear law's formula above, bit for bit, or
/// K_n = m_eff (w0 t_e)^2 / tc^2 with the clamped law's end of contact).
pub fn stiffness_from_contact_time_for(normal: NormalModel, m_eff: f64, e: f64, tc: f64) -> f64 {
    match normal {
        NormalModel::Linear => stiffness_from_contact_time(m_eff, e, tc),
        NormalModel::ClampedLinear => {
            let w0t = clamped_contact_time_w0(clamped_damping_ratio(e));
            m_eff * w0t * w0t / (tc * tc)
        }
    }
}

/// Contact time of the linear spring-dashpot: t_c = pi / (w0 sqrt(1 - z^2)).
pub fn contact_time(kn: f64, m_eff: f64, e: f64) -> f64 {
    let z = damping_ratio(e);
    PI / ((kn / m_eff).sqrt() * (1.0 - z * z).sqrt())
}

/// Why two materials cannot be paired.
#[derive(Clone, Debug, PartialEq)]
pub struct MixError(pub String);

/// Coefficients of a particle-particle pair: arithmetic means of restitution
/// and friction, springs in series for fixed stiffnesses (so a material with
/// itself keeps its K_n), the mean contact time for contact-time materials.
pub fn mix(a: &Material, b: &Material) -> Result<PairCoefficients, MixError> {
    mix_for(NormalModel::Linear, a, b)
}

/// [`mix`] under the normal law `normal` (its damping and contact time).
pub fn mix_for(
    normal: NormalModel,
    a: &Material,
    b: &Material,
) -> Result<PairCoefficients, MixError> {
    let restitution = 0.5 * (a.restitution + b.restitution);
    let stiffness = match (a.stiffness, b.stiffness) {
        (Stiffness::Normal(ka), Stiffness::Normal(kb)) => {
            PairStiffness::Fixed(2.0 * ka * kb / (ka + kb))
        }
        (Stiffness::ContactTime(ta), Stiffness::ContactTime(tb)) => {
            let tc = 0.5 * (ta + tb);
            PairStiffness::PerEffectiveMass(stiffness_from_contact_time_for(
                normal,
                1.0,
                restitution,
                tc,
            ))
        }
        _ => {
            return Err(MixError(format!(
                "materials '{}' and '{}' set their stiffness in different ways (Normal and \
                 ContactTime): give both the same kind",
                a.name, b.name
            )))
        }
    };
    Ok(PairCoefficients {
        stiffness,
        damping_ratio: damping_ratio_for(normal, restitution),
        friction: 0.5 * (a.friction + b.friction),
        rolling_friction: 0.5 * (a.rolling_friction + b.rolling_friction),
    })
}

/// Coefficients of a particle against a wall: the particle's own material,
/// with its wall friction (and its wall stiffness, if given).
pub fn against_wall(a: &Material) -> PairCoefficients {
    against_wall_for(NormalModel::Linear, a)
}

/// [`against_wall`] under the normal law `normal`.
pub fn against_wall_for(normal: NormalModel, a: &Material) -> PairCoefficients {
    let stiffness = match a.stiffness {
        Stiffness::Normal(k) => PairStiffness::Fixed(a.wall_stiffness.unwrap_or(k)),
        Stiffness::ContactTime(tc) => PairStiffness::PerEffectiveMass(
            stiffness_from_contact_time_for(normal, 1.0, a.restitution, tc),
        ),
    };
    PairCoefficients {
        stiffness,
        damping_ratio: damping_ratio_for(normal, a.restitution),
        friction: a.wall_friction,
        rolling_friction: a.rolling_friction,
    }
}

/// The coefficients of every material pair and every material against walls.
#[derive(Clone, Debug, PartialEq)]
pub struct MaterialTable {
    pub materials: Vec<Material>,
    normal: NormalModel,
    count: usize,
    pairs: Vec<PairCoefficients>,
    walls: Vec<PairCoefficients>,
}

impl MaterialTable {
    /// The table of the linear normal law.
    pub fn new(materials: Vec<Material>) -> Result<Self, MixError> {
        Self::with_normal(materials, NormalModel::Linear)
    }

    /// The table of the normal law `normal`: its damping ratios give each
    /// pair's restitution under that law.
    pub fn with_normal(materials: Vec<Material>, normal: NormalModel) -> Result<Self, MixError> {
        let count = materials.len();
        let mut pairs = Vec::with_capacity(count * count);
        for a in &materials {
            for b in &materials {
                pairs.push(mix_for(normal, a, b)?);
            }
        }
        let walls = materials
            .iter()
            .map(|a| against_wall_for(normal, a))
            .collect();
        Ok(Self {
            materials,
            normal,
            count,
            pairs,
            walls,
        })
    }

    pub fn pair(&self, a: usize, b: usize) -> &PairCoefficients {
        &self.pairs[a * self.count + b]
    }

    pub fn wall(&self, a: usize) -> &PairCoefficients {
        &self.walls[a]
    }

    pub fn len(&self) -> usize {
        self.count
    }

    /// The normal law the damping ratios are for.
    pub fn normal(&self) -> NormalModel {
        self.normal
    }

    pub fn is_empty(&self) -> bool {
        self.count == 0
    }

    pub fn index_of(&self, name: &str) -> Option<usize> {
        self.materials.iter().position(|m| m.name == name)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn bead(stiffness: Stiffness) -> Material {
        Material {
            name: "bead".into(),
            density: 1600.0,
            restitution: 0.45,
            friction: 0.3,
            wall_friction: 0.3,
            stiffness,
            wall_stiffness: None,
            rolling_friction: 0.01,
        }
    }

    #[test]
    fn a_wall_stiffness_sets_the_wall_spring_only() {
        let mut m = bead(Stiffness::Normal(2.946e4));
        m.wall_stiffness = Some(4.466e4);
        assert_eq!(against_wall(&m).stiffness, PairStiffness::Fixed(4.466e4));
        assert_eq!(
            mix(&m, &m).unwrap().stiffness,
            PairStiffness::Fixed(2.946e4)
        );
    }

    #[test]
    fn contact_time_and_stiffness_are_inverse() {
        let k = stiffness_from_contact_time(2e-4, 0.4, 8e-5);
        assert_relative_eq!(contact_time(k, 2e-4, 0.4), 8e-5, max_relative = 1e-12);
    }

    #[test]
    fn a_material_with_itself_keeps_its_coefficients() {
        let m = bead(Stiffness::Normal(3.2e5));
        let p = mix(&m, &m).unwrap();
        assert_eq!(p.stiffness, PairStiffness::Fixed(3.2e5));
        assert_relative_eq!(p.damping_ratio, damping_ratio(0.45));
        assert_relative_eq!(p.friction, 0.3);
    }

    #[test]
    fn contact_time_materials_give_that_time_for_any_mass() {
        let m = bead(Stiffness::ContactTime(1e-4));
        let p = mix(&m, &m).unwrap();
        for m_eff in [1e-5, 1e-3, 1.0] {
            let k = p.normal_stiffness(m_eff);
            assert_relative_eq!(contact_time(k, m_eff, 0.45), 1e-4, max_relative = 1e-12);
        }
    }

    #[test]
    fn the_clamped_damping_of_an_elastic_impact_is_zero() {
        assert_eq!(clamped_damping_ratio(1.0), 0.0);
        assert_eq!(damping_ratio_for(NormalModel::ClampedLinear, 1.0), 0.0);
        assert_relative_eq!(clamped_restitution(0.0), 1.0);
        // Undamped: the force vanishes with the overlap, at half a period.
        assert_relative_eq!(clamped_contact_time_w0(0.0), PI);
    }

    #[test]
    fn the_clamped_damping_round_trips_to_the_restitution() {
        for e in [1e-3, 0.05, 0.1, 0.3, 0.45, 0.5, 0.7, 0.9, 0.99, 0.999_999] {
            let z = clamped_damping_ratio(e);
            assert!(
                (clamped_restitution(z) - e).abs() < 1e-9 * e,
                "e = {e}: z = {z} gives {}",
                clamped_restitution(z)
            );
        }
    }

    #[test]
    fn the_clamped_end_of_contact_is_continuous_across_its_three_forms() {
        // z = 1/sqrt(2): w t_e = pi/2 from both sides; z = 1: t_e = 2 / w0, e = e^-2.
        let h = std::f64::consts::FRAC_1_SQRT_2;
        let w = (1.0 - 0.5f64).sqrt();
        assert_relative_eq!(
            clamped_contact_time_w0(h),
            PI / 2.0 / w,
            max_relative = 1e-12
        );
        assert_relative_eq!(
            clamped_contact_time_w0(h - 1e-9),
            clamped_contact_time_w0(h + 1e-9),
            max_relative = 1e-7
        );
        assert_relative_eq!(
            clamped_restitution(1.0),
            (-2.0f64).exp(),
            max_relative = 1e-12
        );
        assert_relative_eq!(
            clamped_restitution(1.0 - 1e-7),
            clamped_restitution(1.0 + 1e-7),
            max_relative = 1e-5
        );
        // Monotone in z.
        let mut last = 1.0;
        for k in 1..400 {
            let e = clamped_restitution(k as f64 * 0.01);
            assert!(e < last, "z = {}: {e} >= {last}", k as f64 * 0.01);
            last = e;
        }
    }

    #[test]
    fn the_clamped_closed_form_matches_a_fine_integration_of_the_ode() {
        // delta'' = -max(0, delta + 2 z delta') (w0 = 1, v0 = 1), RK4 at h = 1e-5
        // (error ~h^4, plus up to one step in locating the end: bounded at 1e-4).
        for z in [0.1, 0.5, 0.8, 1.5] {
            let f = |d: f64, v: f64| -(d + 2.0 * z * v).max(0.0);
            let (mut d, mut v, mut t, h) = (0.0f64, 1.0f64, 0.0f64, 1e-5);
            loop {
                let (k1d, k1v) = (v, f(d, v));
                let (k2d, k2v) = (v + 0.5 * h * k1v, f(d + 0.5 * h * k1d, v + 0.5 * h * k1v));
                let (k3d, k3v) = (v + 0.5 * h * k2v, f(d + 0.5 * h * k2d, v + 0.5 * h * k2v));
                let (k4d, k4v) = (v + h * k3v, f(d + h * k3d, v + h * k3v));
                d += h / 6.0 * (k1d + 2.0 * k2d + 2.0 * k3d + k4d);
                v += h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
                t += h;
                if t > 1e-3 && d + 2.0 * z * v <= 0.0 {
                    break;
                }
            }
            assert!(
                (t - clamped_contact_time_w0(z)).abs() < 1e-4,
                "z = {z}: t_e {t}"
            );
            assert!(
                (-v - clamped_restitution(z)).abs() < 1e-4,
                "z = {z}: e {}",
                -v
            );
        }
    }

    #[test]
    fn the_linear_damping_ratio_is_the_closed_form() {
        // beta / w = -ln(e) / pi for the unclamped law: e = exp(-pi beta / w).
        for e in [0.1, 0.3, 0.5, 0.9] {
            let z = damping_ratio(e);
            let beta_over_w = z / (1.0 - z * z).sqrt();
            assert_relative_eq!(beta_over_w, -e.ln() / PI, max_relative = 1e-12);
        }
    }

    #[test]
    fn clamping_with_the_linear_damping_gives_a_higher_restitution() {
        // Clamping cuts off the dashpot's pull at the end of the contact, which
        // slows the separating bodies: with the uncorrected (linear) damping the
        // clamped law rebounds faster, e' = exp(-z (pi - 2 phi) / w) with
        // tan(phi) = z / w, above e = exp(-z pi / w). So the corrected damping is
        // larger than the linear one.
        for e in [0.3, 0.5, 0.7, 0.9] {
            let z = damping_ratio(e);
            let w = (1.0 - z * z).sqrt();
            let phi = (z / w).atan();
            let closed = (-z * (PI - 2.0 * phi) / w).exp();
            let clamped = clamped_restitution(z);
            assert_relative_eq!(clamped, closed, max_relative = 1e-12);
            assert!(clamped > e, "e = {e}: clamped gives {clamped}");
            // e' = e * exp(2 z phi / w).
            assert_relative_eq!(clamped, e * (2.0 * z * phi / w).exp(), max_relative = 1e-12);
            assert!(clamped_damping_ratio(e) > z);
        }
        // A known value: e = 0.5, z = 0.215454, phi = 0.217156: e' = 0.550283.
        assert_relative_eq!(
            clamped_restitution(damping_ratio(0.5)),
            0.550283,
            epsilon = 1e-6
        );
    }

    #[test]
    fn clamped_contact_time_materials_give_that_time() {
        let m = bead(Stiffness::ContactTime(1e-4));
        let p = mix_for(NormalModel::ClampedLinear, &m, &m).unwrap();
        let z = p.damping_ratio;
        for m_eff in [1e-5, 1.0] {
            let w0 = (p.normal_stiffness(m_eff) / m_eff).sqrt();
            assert_relative_eq!(clamped_contact_time_w0(z) / w0, 1e-4, max_relative = 1e-12);
        }
        // The linear table is unchanged by the new path.
        assert_eq!(
            mix_for(NormalModel::Linear, &m, &m).unwrap(),
            mix(&m, &m).unwrap()
        );
    }

    #[test]
    fn mixing_stiffness_kinds_is_an_error() {
        let a = bead(Stiffness::Normal(1e5));
        let mut b = bead(Stiffness::ContactTime(1e-4));
        b.name = "other".into();
        assert!(mix(&a, &b).unwrap_err().0.contains("different ways"));
    }
}
