//! Wall loads: the force and torque each wall (and each wall element) takes
//! from the particles, for silo-load questions (Janssen). The force pass of
//! either backend records each wall contact's force and torque on its
//! particle when the scene asks (`output.wall_loads`: nothing is recorded
//! otherwise); this module sums the records, once for both backends, in f64
//! and in particle-id order, so that the sums do not depend on threads or on
//! the order a backend keeps its particles in.
//!
//! The wall takes the reaction of what its contacts exert on the particle:
//! the force -F, and, about the world origin, the torque -(x × F + T), x
//! the particle's centre, F and T the contact's force and torque on the
//! particle (T about the centre, a rolling resistance's couple included).
//! That is the angular momentum balance of the contact; it needs no contact
//! point. The torque about another point p is T_o - p × F_wall.

pub use crate::model::wall_bands::{BandLoad, Bands};
use crate::model::ModelWall;
use crate::physics::geometry::WallElement;

/// One wall contact of a particle at the last force evaluation: the element
/// (an index into all walls' elements, in model order), and the contact's
/// force (N) and torque about the particle's centre (N m) on the particle.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct WallHit {
    pub element: u32,
    pub force: [f64; 3],
    pub torque: [f64; 3],
}

/// What one wall, or one element, takes from the particles.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Load {
    /// Force on the wall, N.
    pub force: [f64; 3],
    /// Torque on the wall about the world origin, N m.
    pub torque: [f64; 3],
    /// Contacts that carry it.
    pub contacts: u32,
}

/// One element's load: its wall (model order) and its index within the wall.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ElementLoad {
    pub wall: u32,
    pub element: u32,
    pub load: Load,
}

/// The walls' loads at the last force evaluation (`State::wall_loads`).
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct WallLoads {
    /// One per wall of the model, in its order (a removed gate takes none).
    pub walls: Vec<Load>,
    /// The elements in contact, in ascending order of wall then element.
    /// A polyhedron's face lying across coplanar elements is one contact,
    /// counted at the first of them (docs/PHYSICS.md, "Walls").
    pub elements: Vec<ElementLoad>,
    /// Wall contacts the backend found but could not record (the GPU keeps
    /// at most 8 per particle); 0 on the CPU. Their loads are missing.
    pub missed: u32,
    /// The banded wall's load by height (`Model::wall_bands`), bottom up;
    /// empty without bands.
    pub bands: Vec<BandLoad>,
}

impl Load {
    fn add(&mut self, at: [f64; 3], hit: &WallHit) {
        let (x, f, t) = (at, hit.force, hit.torque);
        let moment = [
            x[1] * f[2] - x[2] * f[1] + t[0],
            x[2] * f[0] - x[0] * f[2] + t[1],
            x[0] * f[1] - x[1] * f[0] + t[2],
        ];
        for k in 0..3 {
            self.force[k] -= f[k];
            self.torque[k] -= moment[k];
        }
        self.contacts += 1;
    }
}

/// Sums the particles' wall hits into loads, and into `bands` where the
/// model has them. `particles` yields, in particle-id order, each
/// particle's centre (m) and its hits in the order its force pass added them.
pub fn sum<'a>(
    walls: &[ModelWall],
    bands: Option<&Bands>,
    particles: impl Iterator<Item = ([f64; 3], &'a [WallHit])>,
) -> WallLoads {
    // The wall of each element, and the element's index within it.
    let owner: Vec<(u32, u32)> = walls
        .iter()
        .enumerate()
        .flat_map(|(w, wall)| (0..wall.elements.len() as u32).map(move |e| (w as u32, e)))
        .collect();
    let mut loads = WallLoads {
        walls: vec![Load::default(); walls.len()],
        elements: Vec::new(),
        missed: 0,
        bands: bands.map_or(Vec::new(), |b| vec![BandLoad::default(); b.areas.len()]),
    };
    let mut by_element: Vec<Option<Load>> = Vec::new();
    for (at, hits) in particles {
        for hit in hits {
            let (w, e) = owner[hit.element as usize];
            loads.walls[w as usize].add(at, hit);
            if let Some(b) = bands.filter(|b| b.wall == w as usize) {
                add_to_band(
                    b,
                    &mut loads.bands,
                    &walls[w as usize].elements[e as usize],
                    at,
                    hit,
                );
            }
            let e = hit.element as usize;
            if by_element.len() <= e {
                by_element.resize(e + 1, None);
            }
            by_element[e].get_or_insert_with(Load::default).add(at, hit);
        }
    }
    loads.elements = by_element
        .into_iter()
        .enumerate()
        .filter_map(|(e, load)| {
            let (wall, element) = owner[e];
            load.map(|load| ElementLoad {
                wall,
                element,
                load,
            })
        })
        .collect();
    loads
}

/// One hit into its band, by the height of the particle's centre `at`.
fn add_to_band(b: &Bands, out: &mut [BandLoad], e: &WallElement<f64>, at: [f64; 3], hit: &WallHit) {
    let up = nalgebra::Vector3::from(b.up);
    let k = b.band_of(nalgebra::Vector3::from(at).dot(&up));
    let n = match e {
        WallElement::Plane { normal, .. } | WallElement::Polygon { normal, .. } => normal,
    };
    // The wall takes the reaction of the contact's force on the particle.
    let f = -nalgebra::Vector3::from(hit.force);
    let along = f.dot(n);
    let band = &mut out[k];
    band.normal += along.abs();
    band.shear -= (f - n * along).dot(&up);
    band.contacts += 1;
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::geometry::WallElement;
    use nalgebra::Vector3;

    fn plane() -> WallElement<f64> {
        WallElement::Plane {
            point: Vector3::zeros(),
            normal: Vector3::z(),
        }
    }

    fn wall(name: &str, elements: usize) -> ModelWall {
        ModelWall {
            name: name.into(),
            elements: vec![plane(); elements],
            removed_at: None,
            material: None,
            motion: None,
        }
    }

    /// A particle at x pushed by force F at a contact point c on the wall,
    /// with torque about its centre (c - x) × F: the wall takes -F and, about
    /// the origin, c × (-F), whatever x is.
    #[test]
    fn the_wall_takes_the_reaction_about_the_contact_point() {
        let walls = [wall("floor", 1), wall("side", 2)];
        let x = Vector3::new(0.3, -0.2, 0.5);
        let c = Vector3::new(0.31, -0.2, 0.49);
        let f = Vector3::new(0.1, 0.2, 3.0);
        let t = (c - x).cross(&f);
        let hit = |element| WallHit {
            element,
            force: f.into(),
            torque: t.into(),
        };
        let hits = [hit(0), hit(2), hit(2)];
        let loads = sum(&walls, None, [(x.into(), &hits[..])].into_iter());
        let expect_t = c.cross(&-f);
        let close = |a: [f64; 3], b: Vector3<f64>| (Vector3::from(a) - b).norm() < 1e-15;
        assert!(close(loads.walls[0].force, -f));
        assert!(close(loads.walls[0].torque, expect_t));
        assert!(close(loads.walls[1].force, -2.0 * f));
        assert!(close(loads.walls[1].torque, 2.0 * expect_t));
        assert_eq!(loads.walls[1].contacts, 2);
        assert_eq!(loads.elements.len(), 2);
        assert_eq!((loads.elements[1].wall, loads.elements[1].element), (1, 1));
        assert_eq!(loads.elements[1].load.contacts, 2);
    }
}
