//! Walls, part of the force stage: the scene's walls as elements in the
//! backend's real type, the rule that turns a particle's touches of one mesh
//! into contacts (a sphere resting where two triangles meet touches both
//! along their shared edge, but must feel one contact; a polyhedron face
//! across two coplanar elements is one contact: docs/PHYSICS.md, "Walls"),
//! and the sum of a particle's wall forces after its particle contacts.

use crate::contact_state::{Gathered, Laws, SpringSwap, WALL_KEY};
use crate::particles::Particle;
use crate::shapes::Shapes;
use dem_core::model::ModelWall;
use dem_core::physics::contact_law::{contact_force, normal_contact_force, ContactGeometry};
use dem_core::physics::geometry::element_origin;
use dem_core::physics::geometry::{point_on_polygon, Region, WallElement};
use dem_core::physics::narrow_phase::wall_contact;
use dem_core::physics::polyhedron_contact::Manifold;
use dem_core::physics::wall_grid::WallGrid;
use dem_core::physics::wall_motion::{WallMotion, WallPose};
use dem_core::position::Position;
use dem_core::real::{vec_of, vec_to_f64, Real};
use dem_core::wall_loads::WallHit;
use nalgebra::Vector3;

#[derive(Clone, Debug)]
pub struct Walls<R: Real> {
    /// Each element relative to its origin (dem-core `physics::geometry::element_origin`;
    /// the world's origin where `Position::ELEMENT_FRAMES` is off, in f64): a
    /// particle is placed in that frame by a difference of positions
    /// (`Walls::place_particle`), and its contacts are brought to the particle's own
    /// frame (centre at the origin).
    pub elements: Vec<WallElement<R>>,
    pub origins: Vec<R::Pos>,
    /// The wall each element belongs to.
    pub wall_of: Vec<u32>,
    pub removed_at: Vec<Option<f64>>,
    /// Each wall's material (an index of the scene's), or `None`.
    pub material: Vec<Option<usize>>,
    /// Each wall's prescribed motion, and its pose at the time the walls were
    /// last placed (`moving_walls.rs`); `None` for a fixed wall: no transform.
    pub motion: Vec<Option<WallMotion>>,
    pub poses: Vec<Option<WallPose<R>>>,
    /// Whether any wall has a material, and whether any moves: without them the
    /// contact search and law take today's path, a predictable branch each.
    pub any_material: bool,
    pub any_moving: bool,
    /// The elements near a point, for points that look no farther than
    /// `grid_reach` (dem-core `physics::wall_grid`).
    pub grid: WallGrid,
    pub grid_reach: f64,
    /// Whether the force pass records each wall contact (`Scratch::hits`)
    /// for the wall loads (the scene's `output.wall_loads`).
    pub record_loads: bool,
    /// Any of the three: a wall contact takes `add_special_contact`.
    pub special: bool,
}

/// A touch of a wall element by a particle.
#[derive(Clone, Copy, Debug)]
pub struct WallTouch<R: Real> {
    pub element: u32,
    pub geo: ContactGeometry<R>,
    pub region: Region,
}

/// Reusable buffers of one worker thread's wall contacts.
pub struct Scratch<R: Real> {
    pub(crate) touches: Vec<WallTouch<R>>,
    /// A polyhedron's wall contacts: first element and the merged manifold.
    pub(crate) manifolds: Vec<(u32, Manifold<R>)>,
    /// The wall contacts of the particle last summed, when the wall loads
    /// are recorded (`Walls::record_loads`).
    pub(crate) hits: Vec<WallHit>,
    /// The gather's pair contacts of the particle last summed where it is
    /// body a (partner's index, force on it), when `record_pairs` (fields).
    pub(crate) pairs: Vec<(u32, Vector3<R>)>,
    pub(crate) record_pairs: bool,
}

impl<R: Real> Default for Scratch<R> {
    fn default() -> Self {
        Self {
            touches: Vec::new(),
            manifolds: Vec::new(),
            hits: Vec::new(),
            pairs: Vec::new(),
            record_pairs: false,
        }
    }
}

impl<R: Real> Walls<R> {
    /// The walls' elements, with a grid for searches that reach no farther
    /// than `reach` (m: the largest bounding radius plus the skin).
    /// `voxel` is the voxel of f32 positions (dem-core `position`).
    pub fn new(walls: &[ModelWall], reach: f64, record_loads: bool, voxel: f64) -> Self {
        let all: Vec<WallElement<f64>> = walls
            .iter()
            .flat_map(|w| w.elements.iter().cloned())
            .collect();
        let origins: Vec<[f64; 3]> = all
            .iter()
            .map(|e| {
                if R::Pos::ELEMENT_FRAMES {
                    element_origin(e)
                } else {
                    [0.0; 3]
                }
            })
            .collect();
        let mut out = Walls {
            elements: all
                .iter()
                .zip(&origins)
                .map(|(e, o)| convert(e, o))
                .collect(),
            origins: origins
                .iter()
                .map(|o| R::Pos::from_f64(*o, voxel))
                .collect(),
            wall_of: Vec::new(),
            removed_at: Vec::new(),
            material: Vec::new(),
            motion: Vec::new(),
            poses: Vec::new(),
            any_material: walls.iter().any(|w| w.material.is_some()),
            any_moving: walls.iter().any(|w| w.motion.is_some()),
            grid: WallGrid::build(&all, reach),
            grid_reach: reach,
            record_loads,
            special: false,
        };
        out.special = out.any_material || out.any_moving || record_loads;
        for (w, wall) in walls.iter().enumerate() {
            out.removed_at.push(wall.removed_at);
            out.material.push(wall.material);
            out.motion.push(wall.motion);
            out.poses.push(wall.motion.map(|m| m.pose_in(0.0)));
            out.wall_of
                .extend(std::iter::repeat_n(w as u32, wall.elements.len()));
        }
        out
    }

    /// Elements of the walls in place at `time` whose distance from `p` is
    /// below `reach`, in element order, by a scan of all elements: a removed
    /// gate leaves the contact search at the first list rebuild after it has gone.
    pub fn near<'a>(
        &'a self,
        p: &'a Vector3<R>,
        reach: R,
        time: f64,
    ) -> impl Iterator<Item = u32> + 'a {
        self.elements
            .iter()
            .enumerate()
            .filter(move |(i, e)| {
                let w = self.wall_of[*i] as usize;
                if !self.present(w, time) {
                    return false;
                }
                let q = if self.any_moving {
                    self.in_frame_cold(*i, p)
                } else {
                    self.place_approx(*i, p)
                };
                e.distance(&q) < reach
            })
            .map(|(i, _)| i as u32)
    }

    /// Whether searches reaching no farther than `reach` go through the grid:
    /// walls of more than `SCAN_UP_TO` elements, and a reach within the grid's.
    /// (`reach` is asked only for such walls.) Not with a moving wall: the grid
    /// holds every element where it is at t = 0, and a moving wall's elements
    /// are searched in its own frame, by the scan (one grid per moving wall,
    /// queried in that frame, would lift this).
    pub fn gridded(&self, reach: impl FnOnce() -> f64) -> bool {
        !self.any_moving
            && self.elements.len() > SCAN_UP_TO
            && reach() <= self.grid_reach * (1.0 + 1e-4)
    }

    /// What [`Walls::near`] finds, in the same order, through the grid (for a
    /// reach where [`Walls::gridded`]).
    pub fn near_gridded<'a>(
        &'a self,
        p: &'a Vector3<R>,
        reach: R,
        time: f64,
    ) -> impl Iterator<Item = u32> + 'a {
        self.grid.candidates(vec_to_f64(p)).filter(move |&i| {
            let e = i as usize;
            self.present(self.wall_of[e] as usize, time)
                && self.elements[e].distance(&self.place_approx(e, p)) < reach
        })
    }

    /// Position `p` in fixed element `e`'s frame: relative to the element's
    /// origin, by a difference of positions, where elements are held in frames
    /// (f32); the world position otherwise (f64, as the reference always had it).
    #[inline(always)]
    pub fn place_particle(&self, e: usize, p: &R::Pos) -> Vector3<R> {
        if R::Pos::ELEMENT_FRAMES {
            self.origins[e].to(p)
        } else {
            p.approx()
        }
    }

    /// A rounded position (the list build's, or a moving wall's frame point)
    /// in element `e`'s frame.
    #[inline(always)]
    pub fn place_approx(&self, e: usize, p: &Vector3<R>) -> Vector3<R> {
        if R::Pos::ELEMENT_FRAMES {
            p - self.origins[e].approx()
        } else {
            *p
        }
    }

    /// Whether wall `w` is still in place at `time`.
    #[inline(always)]
    pub fn present(&self, w: usize, time: f64) -> bool {
        self.removed_at[w].is_none_or(|t| time < t)
    }

    /// The contacts of a sphere with the listed elements of the walls in place
    /// at `time`. Touches are de-duplicated across all walls (a sphere where two
    /// triangles, or two polygon walls such as a floor and the gate beside it, meet
    /// touches both at the same line but must feel one contact): face touches
    /// count; an edge or vertex touch counts only if its point is not on a
    /// polygon already touched by its face, nor the point of a touch already counted.
    /// Each contact is in the particle's frame (its centre at the origin).
    pub fn contacts(
        &self,
        pos: &R::Pos,
        radius: R,
        near: &[u32],
        time: f64,
        out: &mut Vec<WallTouch<R>>,
    ) {
        out.clear();
        if self.any_moving {
            self.touches_moving(pos, radius, near, time, out);
        } else {
            for &e in near {
                if self.present(self.wall_of[e as usize] as usize, time) {
                    let at = self.place_particle(e as usize, pos);
                    if let Some((geo, region)) = self.elements[e as usize].contact(&at, radius) {
                        out.push(WallTouch {
                            element: e,
                            geo: to_law_frame(&geo, &at),
                            region,
                        });
                    }
                }
            }
        }
        if out.len() > 1 {
            let touches: Vec<WallTouch<R>> = std::mem::take(out);
            self.keep_distinct(touches, pos, radius, out);
        }
    }

    /// Appends to `out` the touches that are distinct contacts:
    /// faces first, then edges and vertices. A touch is dropped if its closest
    /// point is that of a touch already kept (two coplanar triangles both
    /// "contain" a centre right over their shared edge), and an edge or vertex
    /// touch also if its point lies on a triangle already touched by its face.
    fn keep_distinct(
        &self,
        mut touches: Vec<WallTouch<R>>,
        pos: &R::Pos,
        radius: R,
        out: &mut Vec<WallTouch<R>>,
    ) {
        let first = out.len();
        // Two triangles' closest points on their shared edge differ by rounding of the
        // coordinates: a few epsilon of |position| (f32: 3e-8 m at 0.5 m), or 1e-6 r.
        let scale = pos.approx().norm() + radius;
        let tol = (radius * R::of(1e-6)).max(scale * R::default_epsilon() * R::of(64.0));
        let closest = |t: &WallTouch<R>| t.geo.point + t.geo.normal * (t.geo.overlap * R::of(0.5));
        touches.sort_by_key(|t| !matches!(t.region, Region::Face));
        for t in &touches {
            let q = closest(t);
            let duplicate = out[first..].iter().any(|kept| {
                let same_point = (closest(kept) - q).norm_squared() <= tol * tol;
                let on_touched_face = !matches!(t.region, Region::Face)
                    && matches!(kept.region, Region::Face)
                    && match &self.elements[kept.element as usize] {
                        WallElement::Polygon { vertices, normal } => {
                            let e = kept.element as usize;
                            let q = self.point_in_frame(e, pos, &q);
                            point_on_polygon(&q, vertices, normal, tol)
                        }
                        WallElement::Plane { .. } => false,
                    };
                same_point || on_touched_face
            });
            if !duplicate {
                out.push(*t);
            }
        }
    }
}

/// Walls of at most this many elements are scanned whole: a lookup in the
/// grid and the merge of its two lists cost more than so few distance tests
/// (the instruction-count gate's rebuild of a box of planes: +6 % through the grid).
const SCAN_UP_TO: usize = 32;

/// Where the law of a wall contact sees the particle's centre: at the origin
/// of the particle's own frame where elements are held in frames (f32), at
/// its world position otherwise (f64: the reference's arithmetic as it was).
#[inline(always)]
pub fn law_centre<R: Real>(me: &Particle<R>) -> Vector3<R> {
    if R::Pos::ELEMENT_FRAMES {
        Vector3::zeros()
    } else {
        me.pos.approx()
    }
}

/// A contact found with the particle at `at` in a fixed element's frame, in
/// the frame of [`law_centre`].
#[inline(always)]
pub fn to_law_frame<R: Real>(geo: &ContactGeometry<R>, at: &Vector3<R>) -> ContactGeometry<R> {
    if R::Pos::ELEMENT_FRAMES {
        ContactGeometry {
            point: geo.point - at,
            ..*geo
        }
    } else {
        *geo
    }
}

/// Element `e` in the backend's type, relative to `origin`.
fn convert<R: Real>(e: &WallElement<f64>, origin: &[f64; 3]) -> WallElement<R> {
    let o = Vector3::from(*origin);
    let local = |v: &Vector3<f64>| vec_of::<R>((v - o).into());
    match e {
        WallElement::Plane { point, normal } => WallElement::Plane {
            point: local(point),
            normal: vec_of((*normal).into()),
        },
        WallElement::Polygon { vertices, normal } => WallElement::Polygon {
            vertices: vertices.iter().map(local).collect(),
            normal: vec_of((*normal).into()),
        },
    }
}

/// What a force pass reads for every particle besides the particle itself:
/// the walls, the scene's law coefficients, the shapes and the step's time.
/// The gather, the pair-once sum and the contact count each make it once.
#[derive(Clone, Copy)]
pub struct Pass<'a, R: Real> {
    pub walls: &'a Walls<R>,
    pub laws: &'a Laws<R>,
    pub shapes: &'a Shapes<R>,
    pub time: f64,
}

/// Adds particle `me`'s wall contacts to `sum`, one by one after its particle
/// contacts (the gather and the pair-once sum both call this, so the two add
/// the same numbers in the same order).
#[inline]
pub fn add_walls<R: Real>(
    sum: &mut Gathered<R>,
    me: &Particle<R>,
    near: &[u32],
    pass: &Pass<R>,
    mut swap: Option<&mut SpringSwap<R>>,
    scratch: &mut Scratch<R>,
) {
    scratch.hits.clear();
    if !me.is_sphere() {
        return add_polyhedron_walls(sum, me, near, pass, swap, scratch);
    }
    let touches = &mut scratch.touches;
    pass.walls
        .contacts(&me.pos, me.radius, near, pass.time, touches);
    for t in touches.iter() {
        let hits = &mut scratch.hits;
        add_wall_contact(sum, me, t.element, &t.geo, pass, swap.as_deref_mut(), hits);
    }
}

/// A polyhedron's wall contacts. A face lying across two coplanar elements
/// (two triangles of a mesh, or a floor and the gate beside it) touches both
/// with the same normal: the two pieces are one contact, merged (deepest
/// overlap, depth-weighted point over all the pieces' points), so the
/// particle does not feel its weight twice (docs/PHYSICS.md, "Polyhedra").
#[inline(never)]
fn add_polyhedron_walls<R: Real>(
    sum: &mut Gathered<R>,
    me: &Particle<R>,
    near: &[u32],
    pass: &Pass<R>,
    mut swap: Option<&mut SpringSwap<R>>,
    scratch: &mut Scratch<R>,
) {
    let Pass {
        walls,
        shapes,
        time,
        ..
    } = *pass;
    let merged = &mut scratch.manifolds;
    merged.clear();
    // Normals closer than this (about 0.08 degrees) are the same plane.
    let parallel = R::one() - R::of(1e-6);
    for &e in near {
        let w = walls.wall_of[e as usize] as usize;
        if !walls.present(w, time) {
            continue;
        }
        let element = &walls.elements[e as usize];
        let m = match walls.pose(w) {
            None => {
                let at = walls.place_particle(e as usize, &me.pos);
                let m = wall_contact(me.solid(shapes), (&at, &me.orient), element);
                m.map(|m| {
                    if R::Pos::ELEMENT_FRAMES {
                        m.shifted(&-at)
                    } else {
                        m
                    }
                })
            }
            Some(pose) => walls.polyhedron_contact_moving(pose, me.solid(shapes), me, e),
        };
        let Some(m) = m else {
            continue;
        };
        match merged
            .iter_mut()
            .find(|(_, k)| k.normal.dot(&m.normal) > parallel)
        {
            Some((_, k)) => k.merge(&m),
            None => merged.push((e, m)),
        }
    }
    for (e, m) in merged.iter() {
        let hits = &mut scratch.hits;
        add_wall_contact(sum, me, *e, &m.geometry(), pass, swap.as_deref_mut(), hits);
    }
}

/// Adds one wall contact of particle `me` with element `element` to `sum`,
/// and to `hits` when the wall loads are recorded.
/// A scene with wall materials, moving walls or wall loads takes `add_special_contact`
/// (moving_walls.rs: the pair's law and the particle's velocity relative to the
/// wall's surface); without them, today's law, after a predictable branch.
#[inline(always)]
fn add_wall_contact<R: Real>(
    sum: &mut Gathered<R>,
    me: &Particle<R>,
    element: u32,
    geo: &ContactGeometry<R>,
    pass: &Pass<R>,
    swap: Option<&mut SpringSwap<R>>,
    hits: &mut Vec<WallHit>,
) {
    let (walls, laws) = (pass.walls, pass.laws);
    if walls.special {
        return walls.add_special_contact(sum, me, element, geo, laws, swap, hits);
    }
    let law = laws.resolve(laws.wall(me.material), me.mass);
    let f = if laws.torque_free {
        normal_contact_force(geo, &me.vel, None, &law)
    } else {
        let spring = swap.map(|w| w.slot(WALL_KEY | element as u64));
        contact_force(
            geo,
            &me.body_at(law_centre(me)),
            None,
            me.mass,
            &law,
            spring,
        )
    };
    sum.force += f.force_on_a;
    sum.torque += f.torque_on_a;
    sum.contacts += 1;
    sum.deepest
        .raise(geo.overlap, me.radius, me.id, None, element);
}

#[cfg(test)]
mod tests {
    use super::*;
    use dem_core::rng::SplitMix64;
    use dem_core::Model;

    /// Through the grid (the conical silo has 129 elements, above `SCAN_UP_TO`)
    /// the elements near a point are those of a scan of all elements, in order,
    /// in f64 and f32, with the gate present and removed.
    #[test]
    fn near_gridded_is_the_scan() {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../data/scenes/conical-silo-stl.ron"
        );
        let model = Model::load(std::path::Path::new(path)).unwrap();
        let reach = model.max_radius() * 1.2;
        fn check<R: Real>(model: &Model, reach: f64) -> usize {
            let voxel = model.voxel_size();
            let walls = Walls::<R>::new(&model.walls, reach, false, voxel);
            assert!(walls.elements.len() > SCAN_UP_TO);
            let mut rng = SplitMix64::new(9);
            let mut found = 0;
            for k in 0..20_000 {
                let p = vec_of::<R>([
                    rng.range(-0.07, 0.07),
                    rng.range(-0.07, 0.07),
                    rng.range(-0.01, 0.31),
                ]);
                let r = R::of(reach * rng.range(0.5, 1.0));
                let time = if k % 2 == 0 { 0.0 } else { 1.0 };
                assert!(walls.gridded(|| r.to_f64()));
                let grid: Vec<u32> = walls.near_gridded(&p, r, time).collect();
                let scan: Vec<u32> = (0..walls.elements.len() as u32)
                    .filter(|&i| {
                        walls.present(walls.wall_of[i as usize] as usize, time)
                            && walls.elements[i as usize]
                                .distance(&walls.place_approx(i as usize, &p))
                                < r
                    })
                    .collect();
                assert_eq!(grid, scan, "at {p:?}, reach {r:?}, t {time}");
                found += scan.len();
            }
            found
        }
        assert!(check::<f64>(&model, reach) > 1000);
        assert!(check::<f32>(&model, reach) > 1000);
    }
}
