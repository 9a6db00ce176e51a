//! The buffers' element types, shared with the shaders: the twin of
//! shaders/bindings.wgsl, `#[repr(C)]` `Pod` structs laid out as its WGSL
//! structs declare them
//! (WGSL aligns `vec3<f32>` to 16 bytes, so a vec3 is followed by a scalar
//! that fills its fourth lane). Each size is tested so that a change on one
//! side cannot silently break the other.

use bytemuck::{Pod, Zeroable};

/// Marks "none": no partner, no cell, an empty spring slot, a sphere's shape.
pub const NONE: u32 = u32::MAX;
/// Spring keys of wall contacts: this bit with the wall element's index.
pub const WALL_KEY: u32 = 1 << 31;

/// Scene-wide constants of the step (a uniform buffer).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct Params {
    pub gravity: [f32; 3],
    pub dt: f32,
    pub n: u32,
    pub cells: u32,
    pub inv_cell: f32,
    pub inv_dt: f32,
    pub n_walls: u32,
    pub n_sinks: u32,
    pub n_materials: u32,
    pub max_overlap: f32,
    pub tangential: u32,
    pub kt_ratio: f32,
    pub ct_ratio: f32,
    pub spring_slots: u32,
    /// Cells are counted from here (the middle of the particles at the start).
    pub grid_origin: [f32; 3],
    /// 0: velocity Verlet; 1: symplectic Euler (`integrator.wgsl`, `kick_lengths`).
    pub integrator: u32,
    /// The domain (dem-core `Guards::domain`), open sides at the largest f32.
    pub domain_min: [f32; 3],
    /// Twice the largest translational kinetic energy: m v^2 is compared with it.
    pub two_max_kinetic: f32,
    pub domain_max: [f32; 3],
    /// 1: the guards warn (`limits.on_breach: Warn`), 0: they stop the run.
    pub warn_only: u32,
    /// The voxel of the positions (dem-core `position`), m.
    pub voxel: f32,
    pub _pad_voxel: [u32; 3],
}

/// One particle's motion, f32. The position is a voxel's centre and an
/// offset from it (dem-core `position::VoxelPos`, shaders/position.wgsl).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct Particle {
    /// The voxel's centre x, y, z, and the bounding radius.
    pub centre_radius: [f32; 4],
    /// vx, vy, vz, mass.
    pub vel_mass: [f32; 4],
    /// wx, wy, wz, moment of inertia (the mean principal moment).
    pub omega_inertia: [f32; 4],
    /// Orientation (x, y, z, w).
    pub orient: [f32; 4],
    /// The offset from the voxel's centre x, y, z (w unused, 0).
    pub offset: [f32; 4],
}

impl Particle {
    /// The position, exactly, in f64.
    pub fn position(&self) -> [f64; 3] {
        [0, 1, 2].map(|k| self.centre_radius[k] as f64 + self.offset[k] as f64)
    }
}

/// A particle's constants and whether it is still in the simulation.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct Info {
    pub id: u32,
    pub material: u32,
    /// Index into the polyhedron table, or [`NONE`] for a sphere.
    pub shape: u32,
    pub alive: u32,
}

/// What the gather found for one particle.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct Force {
    /// Total force, gravity included, N.
    pub force: [f32; 3],
    pub contacts: u32,
    /// Total torque about the centre, N m.
    pub torque: [f32; 3],
    /// Deepest overlap of the contacts counted here / the smaller radius.
    pub ratio: f32,
    /// The other body of that contact: a particle id, or [`WALL_KEY`] | element.
    pub partner: u32,
    /// Pair contacts where this particle has the higher id: with `contacts`,
    /// every contact it is in.
    pub others: u32,
    pub _pad: [u32; 2],
}

/// One wall contact of a particle, recorded by the gather when the scene asks
/// for wall loads (shaders/wall_loads.wgsl): the contact's force and torque
/// on the particle and the element; `count`, in a particle's first slot, is
/// how many wall contacts it had.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct WallHit {
    pub force: [f32; 3],
    pub element: u32,
    pub torque: [f32; 3],
    pub count: u32,
}

/// Slots of [`WallHit`] per particle (`MAX_WALL_HITS` of wall_loads.wgsl).
pub const MAX_WALL_HITS: usize = 8;

/// One wall element: a plane, or a convex polygon whose vertices are in the
/// wall-vertex buffer.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct Wall {
    pub normal: [f32; 3],
    /// 0 plane, 1 polygon.
    pub kind: u32,
    pub point: [f32; 3],
    pub first: u32,
    pub count: u32,
    /// First step at which the element's wall is gone, or [`NONE`].
    pub removed_step: u32,
    /// The wall's material plus one; 0: none, the particle's own wall
    /// coefficients (so a scene without wall materials uploads the bytes it did).
    pub material: u32,
    /// The wall's place among the moving walls plus one (its column of the
    /// pose table, [`WallPoses`]); 0: a fixed wall (the bytes of before).
    pub pose: u32,
    /// The origin of the element's frame (dem-core
    /// `physics::geometry::element_origin`) as a voxel's centre and offset: `point`
    /// and the vertices are relative to it.
    pub origin_centre: [f32; 3],
    pub _pad_origin0: u32,
    pub origin_offset: [f32; 3],
    pub _pad_origin1: u32,
}

/// A moving wall's pose at one step (dem-core `WallPose`, in f32):
/// world = rotation * frame + shift, the velocity field velocity + omega x
/// (x - centre), and the rotation as a unit quaternion `turn` (x, y, z, w)
/// for a polyhedron's orientation.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct WallPose {
    /// The rotation's columns (fourth lanes unused).
    pub rotation: [[f32; 4]; 3],
    pub shift: [f32; 4],
    pub velocity: [f32; 4],
    pub omega: [f32; 4],
    pub centre: [f32; 4],
    pub turn: [f32; 4],
}

impl WallPose {
    /// dem-core's pose in the shaders' form, with its rotation as the unit
    /// quaternion the CPU turns a polyhedron by (dem-cpu's wall_motion.rs).
    pub fn of(p: &dem_core::physics::wall_motion::WallPose<f32>) -> Self {
        let turn = nalgebra::UnitQuaternion::from_rotation_matrix(
            &nalgebra::Rotation3::from_matrix_unchecked(p.rotation),
        );
        let f4 = |v: &nalgebra::Vector3<f32>| [v.x, v.y, v.z, 0.0];
        let c = |k: usize| {
            let col = p.rotation.column(k);
            [col[0], col[1], col[2], 0.0]
        };
        WallPose {
            rotation: [c(0), c(1), c(2)],
            shift: f4(&p.shift),
            velocity: f4(&p.velocity),
            omega: f4(&p.omega),
            centre: f4(&p.centre),
            turn: [turn.i, turn.j, turn.k, turn.w],
        }
    }
}

/// The head of the pose table: the step of its first row and the moving
/// walls per row; rows of [`WallPose`] follow, one per step of a submission.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct WallPoses {
    pub first_step: u32,
    pub moving: u32,
    pub _pad: [u32; 2],
}

/// A sink: particles behind the plane leave.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct Sink {
    pub point: [f32; 4],
    pub normal: [f32; 4],
}

/// Coefficients of one material pair (dem-cpu's `PairLaw`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct PairLaw {
    pub kn_fixed: f32,
    pub kn_per_mass: f32,
    pub two_zeta: f32,
    pub friction: f32,
    pub rolling_friction: f32,
    /// The lowest normal force: 0 for the clamped law, f32::MIN for the linear.
    pub normal_floor: f32,
    pub _pad: [f32; 2],
}

/// Failure bits of [`Status::failed`].
pub const FAILED_NON_FINITE: u32 = 1;
pub const FAILED_OVERLAP: u32 = 2;
pub const FAILED_SPRINGS: u32 = 4;
pub const FAILED_WALL_TOUCHES: u32 = 8;
pub const FAILED_LEFT_DOMAIN: u32 = 16;
pub const FAILED_TOO_FAST: u32 = 32;

/// The device's clock, failure flags and discharge counter.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct Status {
    pub step: u32,
    pub failed: u32,
    pub stopped: u32,
    pub nan_id: u32,
    pub overlap_bits: u32,
    /// The lowest id whose springs or wall contacts overflowed.
    pub capacity_id: u32,
    pub discharged: u32,
    /// The deepest overlap ratio since the start, as f32 bits.
    pub peak_bits: u32,
    /// The first step a particle was outside the domain (or [`NONE`]), and
    /// the lowest id outside at that step.
    pub domain_step: u32,
    pub domain_id: u32,
    /// The same for a particle faster than the guards allow.
    pub speed_step: u32,
    pub speed_id: u32,
    /// How many of the model's poured particles have entered.
    pub pour_next: u32,
    /// The first due poured particle whose place is taken, within a step
    /// ([`NONE`] between steps).
    pub pour_blocked: u32,
    pub _pad: [u32; 2],
}

/// One particle taken out by a sink.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct Discharge {
    pub step: u32,
    pub id: u32,
    pub mass: f32,
    /// Its kinetic plus potential energy as it left, J.
    pub energy: f32,
}

/// A tangential spring (Cundall-Strack) of one contact of one particle.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct Spring {
    pub xi: [f32; 3],
    pub key: u32,
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::mem::size_of;

    #[test]
    fn layouts_match_the_shaders() {
        assert_eq!(size_of::<Params>(), 128);
        assert_eq!(size_of::<Particle>(), 80);
        assert_eq!(size_of::<Info>(), 16);
        assert_eq!(size_of::<Force>(), 48);
        assert_eq!(size_of::<Wall>(), 80);
        assert_eq!(size_of::<Sink>(), 32);
        assert_eq!(size_of::<PairLaw>(), 32);
        assert_eq!(size_of::<Status>(), 64);
        assert_eq!(size_of::<Discharge>(), 16);
        assert_eq!(size_of::<Spring>(), 16);
        assert_eq!(size_of::<WallHit>(), 32);
        assert_eq!(size_of::<WallPose>(), 128);
        assert_eq!(size_of::<WallPoses>(), 16);
    }
}
