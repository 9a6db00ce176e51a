//! # dem-gpu: the GPU backend (in progress)
//!
//! The same physics as dem-cpu in wgpu compute shaders (WGSL), behind the same
//! `Backend` trait. For now this crate holds the buffer layouts that the Rust
//! side and the shaders will share: `#[repr(C)]` `Pod` structs whose fields
//! are 16-byte aligned vec4 groups, because WGSL aligns `vec3<f32>` in storage
//! buffers to 16 bytes (shared/reference/toolchain.md). Each struct's size is
//! tested so that a change here cannot silently break a shader.

use bytemuck::{Pod, Zeroable};
use dem_core::model::ParticleInit;

/// One particle on the device, f32 (64 bytes): what the integrate and contact
/// kernels read and write.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuParticle {
    /// x, y, z, radius.
    pub pos_radius: [f32; 4],
    /// vx, vy, vz, 1 / mass.
    pub vel_inv_mass: [f32; 4],
    /// wx, wy, wz, 1 / moment of inertia.
    pub omega_inv_inertia: [f32; 4],
    /// Orientation quaternion (x, y, z, w), WGSL's order for `vec4`.
    pub orientation: [f32; 4],
}

/// Per-particle constants that the kernels only read (16 bytes).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuParticleInfo {
    pub id: u32,
    pub material: u32,
    pub mass: f32,
    pub inertia: f32,
}

/// Force and torque of one particle from the gather kernel (32 bytes).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuForce {
    /// fx, fy, fz, contacts counted once (as f32; exact below 2^24).
    pub force_contacts: [f32; 4],
    /// tx, ty, tz, deepest overlap / radius.
    pub torque_overlap: [f32; 4],
}

/// Coefficients of one material pair, mirroring dem-cpu's `PairLaw` (32 bytes).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuPairLaw {
    pub kn_fixed: f32,
    pub kn_per_mass: f32,
    pub two_zeta: f32,
    pub friction: f32,
    pub rolling_friction: f32,
    pub tangential_stiffness_ratio: f32,
    pub tangential_damping_ratio: f32,
    pub _pad: f32,
}

/// Scene-wide uniforms (48 bytes).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuParams {
    /// gx, gy, gz, dt.
    pub gravity_dt: [f32; 4],
    /// Grid origin x, y, z and the inverse cell size.
    pub grid_origin_inv_cell: [f32; 4],
    pub grid_dims: [u32; 3],
    pub particle_count: u32,
}

impl GpuParticle {
    pub fn from_init(p: &ParticleInit) -> Self {
        let q = p.orientation.quaternion();
        let r = p.radius as f32;
        Self {
            pos_radius: [
                p.position.x as f32,
                p.position.y as f32,
                p.position.z as f32,
                r,
            ],
            vel_inv_mass: [
                p.velocity.x as f32,
                p.velocity.y as f32,
                p.velocity.z as f32,
                (1.0 / p.mass) as f32,
            ],
            omega_inv_inertia: [
                p.angular_velocity.x as f32,
                p.angular_velocity.y as f32,
                p.angular_velocity.z as f32,
                (1.0 / p.inertia.mean()) as f32,
            ],
            orientation: [q.i as f32, q.j as f32, q.k as f32, q.w as f32],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::mem::{align_of, size_of};

    #[test]
    fn layouts_match_what_the_shaders_will_declare() {
        assert_eq!(size_of::<GpuParticle>(), 64);
        assert_eq!(size_of::<GpuParticleInfo>(), 16);
        assert_eq!(size_of::<GpuForce>(), 32);
        assert_eq!(size_of::<GpuPairLaw>(), 32);
        assert_eq!(size_of::<GpuParams>(), 48);
        for size in [
            size_of::<GpuParticle>(),
            size_of::<GpuForce>(),
            size_of::<GpuParams>(),
        ] {
            assert_eq!(
                size % 16,
                0,
                "storage array strides are multiples of 16 bytes"
            );
        }
        assert_eq!(align_of::<GpuParticle>(), 4);
    }

    #[test]
    fn a_particle_converts_with_its_inverse_mass_and_orientation() {
        let model = dem_core::Model::parse(
            r#"Scene(name: "t", gravity: (0, 0, -9.81), time_step: 1e-5, end_time: 1.0,
                materials: [Material(name: "m", density: 1000, restitution: 0.5, friction: 0.3,
                    wall_friction: 0.3, stiffness: Normal(1e5))],
                particles: [Particle(shape: Sphere(radius: 0.01), material: "m", position: (1, 2, 3),
                    velocity: (0, 0, -1))])"#,
            "test",
        )
        .unwrap();
        let g = GpuParticle::from_init(&model.particles[0]);
        assert_eq!(g.pos_radius, [1.0, 2.0, 3.0, 0.01]);
        let mass = 1000.0 * 4.0 / 3.0 * std::f64::consts::PI * 1e-6;
        assert!((g.vel_inv_mass[3] as f64 * mass - 1.0).abs() < 1e-6);
        assert_eq!(g.orientation, [0.0, 0.0, 0.0, 1.0]);
        let bytes: &[u8] = bytemuck::bytes_of(&g);
        assert_eq!(bytes.len(), 64);
    }
}
