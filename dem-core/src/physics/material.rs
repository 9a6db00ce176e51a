//! Materials as a scene gives them, and the coefficients of each contact pair
//! derived from them (docs/PHYSICS.md, "Coefficients").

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

/// C_n = 2 z sqrt(K_n m_eff).
pub fn damping_coefficient(kn: f64, m_eff: f64, damping_ratio: f64) -> f64 {
    2.0 * damping_ratio * (kn * m_eff).sqrt()
}

/// K_n that makes a binary contact of effective mass `m_eff` last `tc`.
pub fn stiffness_from_contact_time(m_eff: f64, e: f64, tc: f64) -> f64 {
    let l = e.ln();
    m_eff * (PI * PI + l * l) / (tc * tc)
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
    let restitution = 0.5 * (a.restitution + b.restitution);
    let stiffness = match (a.stiffness, b.stiffness) {
        (Stiffness::Normal(ka), Stiffness::Normal(kb)) => {
            PairStiffness::Fixed(2.0 * ka * kb / (ka + kb))
        }
        (Stiffness::ContactTime(ta), Stiffness::ContactTime(tb)) => {
            let tc = 0.5 * (ta + tb);
            PairStiffness::PerEffectiveMass(stiffness_from_contact_time(1.0, restitution, tc))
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
        damping_ratio: damping_ratio(restitution),
        friction: 0.5 * (a.friction + b.friction),
        rolling_friction: 0.5 * (a.rolling_friction + b.rolling_friction),
    })
}

/// Coefficients of a particle against a wall: the particle's own material,
/// with its wall friction (and its wall stiffness, if given).
pub fn against_wall(a: &Material) -> PairCoefficients {
    let stiffness = match a.stiffness {
        Stiffness::Normal(k) => PairStiffness::Fixed(a.wall_stiffness.unwrap_or(k)),
        Stiffness::ContactTime(tc) => {
            PairStiffness::PerEffectiveMass(stiffness_from_contact_time(1.0, a.restitution, tc))
        }
    };
    PairCoefficients {
        stiffness,
        damping_ratio: damping_ratio(a.restitution),
        friction: a.wall_friction,
        rolling_friction: a.rolling_friction,
    }
}

/// The coefficients of every material pair and every material against walls.
#[derive(Clone, Debug, PartialEq)]
pub struct MaterialTable {
    pub materials: Vec<Material>,
    count: usize,
    pairs: Vec<PairCoefficients>,
    walls: Vec<PairCoefficients>,
}

impl MaterialTable {
    pub fn new(materials: Vec<Material>) -> Result<Self, MixError> {
        let count = materials.len();
        let mut pairs = Vec::with_capacity(count * count);
        for a in &materials {
            for b in &materials {
                pairs.push(mix(a, b)?);
            }
        }
        let walls = materials.iter().map(against_wall).collect();
        Ok(Self {
            materials,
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
    fn mixing_stiffness_kinds_is_an_error() {
        let a = bead(Stiffness::Normal(1e5));
        let mut b = bead(Stiffness::ContactTime(1e-4));
        b.name = "other".into();
        assert!(mix(&a, &b).unwrap_err().0.contains("different ways"));
    }
}
