//! Moving walls, part of the walls stage: each moving wall placed at the
//! step's time (its pose from dem-core's `WallMotion::pose_at`), a particle
//! taken into the wall's frame for the element tests and the contact brought
//! back, and the wall's share of the Verlet lists' staleness rule (a wall may
//! travel half the skin between rebuilds, the particles the other half).
//! Fixed walls take none of this: their pose is `None`.

use crate::contact_state::{Gathered, Laws, SpringSwap, WALL_KEY};
use crate::particles::Particle;
use crate::walls::{law_centre, to_law_frame, WallTouch, Walls};
use crate::CpuBackend;
use dem_core::physics::contact_law::{contact_force, normal_contact_force, ContactGeometry};
use dem_core::physics::narrow_phase::{wall_contact, Solid};
use dem_core::physics::pair_law::wall_law_index;
use dem_core::physics::polyhedron_contact::Manifold;
use dem_core::physics::wall_motion::WallPose;
use dem_core::position::Position;
use dem_core::real::{vec_to_f64, Real};
use dem_core::wall_loads::WallHit;
use nalgebra::{Rotation3, UnitQuaternion, Vector3};

impl<R: Real> Walls<R> {
    /// Whether any wall moves.
    #[inline(always)]
    pub fn moving(&self) -> bool {
        self.any_moving
    }

    /// Wall `w`'s pose now, `None` for a fixed wall (and at once when none moves).
    #[inline(always)]
    pub fn pose(&self, w: usize) -> Option<&WallPose<R>> {
        if self.any_moving {
            self.poses[w].as_ref()
        } else {
            None
        }
    }

    /// Every moving wall at its pose of time `t`.
    pub fn place(&mut self, t: f64) {
        if !self.any_moving {
            return;
        }
        for (pose, motion) in self.poses.iter_mut().zip(&self.motion) {
            if let Some(m) = motion {
                *pose = Some(m.pose_in(t));
            }
        }
    }

    /// Position `p` in element `e`'s local frame: relative to the element's
    /// origin, in its wall's frame for a moving wall (a moving wall's
    /// contacts are resolved at the f32 spacing of |x|, not of the difference).
    #[inline(always)]
    pub fn in_frame(&self, e: usize, p: &R::Pos) -> Vector3<R> {
        match self.pose(self.wall_of[e] as usize) {
            None => self.place_particle(e, p),
            Some(pose) => self.place_approx(e, &pose.to_frame(&p.approx())),
        }
    }

    /// A rounded position `p` in element `e`'s local frame, for the list
    /// build (which works from rounded positions, as a resumed run rebuilds
    /// them); out of line, so that the element filter stays small enough to
    /// be inlined for scenes without moving walls.
    #[cold]
    #[inline(never)]
    pub fn in_frame_cold(&self, e: usize, p: &Vector3<R>) -> Vector3<R> {
        let frame = match self.pose(self.wall_of[e] as usize) {
            None => *p,
            Some(pose) => pose.to_frame(p),
        };
        self.place_approx(e, &frame)
    }

    /// Point `q` of a contact in the law's frame (`walls::law_centre`: from the
    /// centre of the particle at `p` in f32, the world in f64), in element `e`'s
    /// local frame.
    pub fn point_in_frame(&self, e: usize, p: &R::Pos, q: &Vector3<R>) -> Vector3<R> {
        let frames = R::Pos::ELEMENT_FRAMES;
        match self.pose(self.wall_of[e] as usize) {
            None if frames => self.place_particle(e, p) + q,
            None => *q,
            Some(pose) => {
                let world = if frames { p.approx() + q } else { *q };
                self.place_approx(e, &pose.to_frame(&world))
            }
        }
    }

    /// A sphere's touches of the listed elements of the walls in place at
    /// `time`, in a scene with moving walls: each moving wall's in its frame,
    /// brought back to the world (`Walls::contacts` then de-duplicates them).
    #[inline(never)]
    pub fn touches_moving(
        &self,
        pos: &R::Pos,
        radius: R,
        near: &[u32],
        time: f64,
        out: &mut Vec<WallTouch<R>>,
    ) {
        for &e in near {
            let w = self.wall_of[e as usize] as usize;
            if !self.present(w, time) {
                continue;
            }
            let element = &self.elements[e as usize];
            let at = self.in_frame(e as usize, pos);
            let contact = element
                .contact(&at, radius)
                .map(|(geo, region)| match &self.poses[w] {
                    None => (to_law_frame(&geo, &at), region),
                    Some(pose) => (to_world(pose, &geo, &at), region),
                });
            if let Some((geo, region)) = contact {
                out.push(WallTouch {
                    element: e,
                    geo,
                    region,
                });
            }
        }
    }

    /// A polyhedron's contact with element `e` of a wall at `pose`, in the
    /// world's axes and the particle's frame (its centre at the origin).
    #[inline(never)]
    pub fn polyhedron_contact_moving(
        &self,
        pose: &WallPose<R>,
        solid: Solid<R>,
        me: &Particle<R>,
        e: u32,
    ) -> Option<Manifold<R>> {
        let turn =
            UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(pose.rotation));
        let at = self.in_frame(e as usize, &me.pos);
        let orient = turn.inverse() * me.orient;
        let m = wall_contact(solid, (&at, &orient), &self.elements[e as usize])?;
        Some(if R::Pos::ELEMENT_FRAMES {
            let m = m.shifted(&-at);
            Manifold {
                normal: pose.vector_to_world(&m.normal),
                weighted_sum: pose.rotation * m.weighted_sum,
                patch_moment: pose.rotation * m.patch_moment,
                ..m
            }
        } else {
            Manifold {
                normal: pose.vector_to_world(&m.normal),
                weighted_sum: pose.rotation * m.weighted_sum + pose.shift * m.weight,
                patch_moment: pose.rotation * m.patch_moment + pose.shift * m.patch_weight,
                ..m
            }
        })
    }

    /// Adds particle `me`'s contact with `element` to `sum` in a scene with
    /// wall materials or moving walls: the law of its material against the
    /// wall's (`wall_law_index`), and the particle as the law sees it: against a
    /// moving wall, from the wall's surface at the contact point (its velocity
    /// less the surface's, its spin unchanged: docs/PHYSICS.md, "Moving
    /// walls"), so that the fixed wall's rule applies. The rest as
    /// `walls::add_wall_contact`.
    #[allow(clippy::too_many_arguments)]
    #[inline(never)]
    pub fn add_special_contact(
        &self,
        sum: &mut Gathered<R>,
        me: &Particle<R>,
        element: u32,
        geo: &ContactGeometry<R>,
        laws: &Laws<R>,
        swap: Option<&mut SpringSwap<R>>,
        hits: &mut Vec<WallHit>,
    ) {
        let w = self.wall_of[element as usize] as usize;
        let pair = match self.material[w] {
            None => laws.wall(me.material),
            Some(m) => laws.by_index(wall_law_index(
                laws.materials(),
                me.material as usize,
                Some(m),
            )),
        };
        let law = laws.resolve(pair, me.mass);
        let mut body = me.body_at(law_centre(me));
        if let Some(pose) = &self.poses[w] {
            let point = if R::Pos::ELEMENT_FRAMES {
                me.pos.approx() + geo.point
            } else {
                geo.point
            };
            body.vel -= pose.velocity_at(&point);
        }
        let f = if laws.torque_free {
            normal_contact_force(geo, &body.vel, None, &law)
        } else {
            let spring = swap.map(|s| s.slot(WALL_KEY | element as u64));
            contact_force(geo, &body, None, me.mass, &law, spring)
        };
        sum.force += f.force_on_a;
        sum.torque += f.torque_on_a;
        sum.contacts += 1;
        sum.deepest
            .raise(geo.overlap, me.radius, me.id, None, element);
        if self.record_loads {
            hits.push(WallHit {
                element,
                force: vec_to_f64(&f.force_on_a),
                torque: vec_to_f64(&f.torque_on_a),
            });
        }
    }

    /// For each wall, how far from its axis the particles at `anchors` reach
    /// (rotations; 0 for other motions and fixed walls), plus `margin`.
    pub fn reach_of(&self, anchors: &[Vector3<R>], margin: f64) -> Vec<f64> {
        self.motion
            .iter()
            .map(|m| match m {
                Some(m) if m.axis().is_some() => {
                    anchors
                        .iter()
                        .map(|p| m.axis_distance(&vec_to_f64(p).into()))
                        .fold(0.0, f64::max)
                        + margin
                }
                _ => 0.0,
            })
            .collect()
    }

    /// The most any point within `reach` appears to have moved in a moving
    /// wall's frame between `t0` and `t1`.
    pub fn travel(&self, t0: f64, t1: f64, reach: &[f64]) -> f64 {
        self.motion
            .iter()
            .zip(reach)
            .filter_map(|(m, &r)| m.map(|m| m.travel(t0, t1, r)))
            .fold(0.0, f64::max)
    }
}

/// A contact found in a moving wall's frame with the particle at `at`, in the
/// frame of `walls::law_centre` (f32: its point from the particle's centre
/// along the world's axes; f64: the world point).
#[inline(always)]
fn to_world<R: Real>(
    pose: &WallPose<R>,
    geo: &ContactGeometry<R>,
    at: &Vector3<R>,
) -> ContactGeometry<R> {
    ContactGeometry {
        normal: pose.vector_to_world(&geo.normal),
        point: if R::Pos::ELEMENT_FRAMES {
            pose.vector_to_world(&(geo.point - at))
        } else {
            pose.point_to_world(&geo.point)
        },
        ..*geo
    }
}

impl<R: Real> CpuBackend<R> {
    /// Whether a moving wall has travelled beyond half the skin since the lists
    /// were built (the particles' own drift has the other half: neighbours.rs).
    pub(crate) fn walls_moved_beyond_skin(&self) -> bool {
        if self.lists.wall_reach.is_empty() {
            return false;
        }
        let moved = self
            .walls
            .travel(self.lists.built_time, self.time(), &self.lists.wall_reach);
        moved > 0.5 * self.lists.skin.to_f64()
    }
}
