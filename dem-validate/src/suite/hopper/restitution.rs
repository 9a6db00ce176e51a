//! The restitution the hopper's time step actually gives, from a binary and
//! a wall impact at each hopper particle's mass.

use super::*;

/// The restitution that the hopper's time step actually gives: a binary
/// impact and a wall impact of each hopper particle's mass, at dt = 1e-5 s.
pub(super) fn restitution_section(ctx: &Ctx) -> Result<String, Failure> {
    use std::fmt::Write;
    let mut s = String::from(
        "\n### The restitution the hopper's time step gives\n\n\
         The lab stiffness (3.2e5 N/m) and dt = 1e-5 s resolve a contact in about 8 steps, which \
         is coarse: velocity Verlet with the dashpot then gives a restitution that differs from \
         the material's. Measured on a head-on impact at 0.5 m/s (two spheres of the hopper \
         particle's mass, and one on a wall), the same law and step as the hopper runs:\n\n\
         | particles | impact | e given | e obtained | contact time, s | steps per contact |\n|---|---|---|---|---|---|\n",
    );
    for (kind, values) in [
        (Kind::Dodecahedra, Values::Paper),
        (Kind::Beads, Values::Paper),
        (Kind::Beads, Values::BeadFile),
    ] {
        let config = Config {
            kind,
            angle: 60,
            values,
        };
        let case = config.case(ctx, 1)?;
        let scene = &case.scene;
        let model = dem_core::Model::from_scene(scene, &case.origin)?;
        let m = model.particles.first().map_or(0.0, |p| p.mass);
        let material = scene
            .materials
            .first()
            .cloned()
            .ok_or_else(|| Failure::BadInput(format!("{}: no material", case.origin)))?;
        let density = material.density;
        let r = (3.0 * m / (4.0 * std::f64::consts::PI * density)).cbrt();
        for wall in [false, true] {
            let (e, tc) = impact(scene, &material, r, wall)?;
            let label = match (kind, values) {
                (Kind::Dodecahedra, _) => "dodecahedra's mass (e 0.4)",
                (_, Values::Paper) => "beads (e 0.4)",
                (_, Values::BeadFile) => "beads, bead file (e 0.45)",
            };
            let _ = writeln!(
                s,
                "| {label} | {} | {} | {e:.4} | {tc:.3e} | {:.1} |",
                if wall { "on a wall" } else { "binary" },
                material.restitution,
                tc / model.time_step
            );
        }
    }
    Ok(s)
}

/// Restitution and contact time of a head-on impact at 0.5 m/s.
pub(super) fn impact(
    hopper: &Scene,
    material: &dem_core::physics::material::Material,
    r: f64,
    wall: bool,
) -> Result<(f64, f64), Failure> {
    use dem_core::scene::{ParticleSource, Shape, Wall, WallShape};
    use dem_core::{Backend, Fields};
    let v0 = 0.5;
    let ball = |x: f64, v: f64| ParticleSource::Particle {
        shape: Shape::Sphere { radius: r },
        material: material.name.clone(),
        position: [x, 0.0, 0.0],
        velocity: [v, 0.0, 0.0],
        angular_velocity: [0.0; 3],
        orientation: [1.0, 0.0, 0.0, 0.0],
    };
    let gap = 1e-3 * r;
    let mut scene = Scene::from_ron(
        "(name: \"impact\", gravity: (0.0, 0.0, 0.0), time_step: 1e-5, end_time: 1.0, materials: [])",
        "restitution check",
    )?;
    scene.time_step = hopper.time_step;
    scene.materials = vec![material.clone()];
    scene.contact = hopper.contact.clone();
    if wall {
        scene.particles = vec![ball(r + gap, -v0)];
        scene.walls = vec![Wall {
            name: "wall".into(),
            shape: WallShape::Plane {
                point: [0.0; 3],
                normal: [1.0, 0.0, 0.0],
            },
            removed_at: None,
            material: None,
            motion: None,
        }];
    } else {
        scene.particles = vec![ball(-r - gap, v0), ball(r + gap, -v0)];
    }
    let model = dem_core::Model::from_scene(&scene, "restitution check")?;
    let dt = model.time_step;
    let mut b = dem_cpu::CpuBackend::<f64>::new(
        &model,
        dem_cpu::CpuOptions {
            threads: 1,
            ..Default::default()
        },
    )?;
    let (mut touching, mut first, mut last) = (false, None, 0.0);
    for _ in 0..100_000 {
        b.step(1).map_err(|e| Failure::Stopped(e.to_string()))?;
        let st = b.query(Fields::NONE).summary;
        if st.contacts > 0 {
            touching = true;
            first.get_or_insert(st.time);
            last = st.time;
        } else if touching {
            break;
        }
    }
    let st = b.query(Fields::MOTION);
    let speed = |k: usize| st.velocities[k][0];
    let e = if wall {
        speed(0) / v0
    } else {
        let k_left = if st.positions[0][0] < st.positions[1][0] {
            0
        } else {
            1
        };
        (speed(1 - k_left) - speed(k_left)) / (2.0 * v0)
    };
    // Contacts counted at force evaluations: from the first to the last step in contact.
    Ok((e, last - first.unwrap_or(0.0) + dt))
}
