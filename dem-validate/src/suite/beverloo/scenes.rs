//! The study's scenes: the flat-bottomed boxes (a slot or a square orifice
//! in the floor) built in code, each case's box, and the LIGGGHTS silo read
//! from its scene file.

use super::*;

/// The spheres of the LIGGGHTS silo: d = 1 cm, 1150 kg/m^3, e = 0.4, mu 0.35
/// (particles) and 0.30 (walls), LIGGGHTS' Hooke constants for Y = 1e8 Pa
/// (kn_pp = 2.946e4 N/m: 33 steps per contact at 1e-5 s, 22 at 1.5e-5 s).
pub fn sphere_material() -> Material {
    Material {
        name: "sphere".into(),
        density: RHO,
        restitution: 0.4,
        friction: 0.35,
        wall_friction: 0.30,
        stiffness: Stiffness::Normal(2.946e4),
        wall_stiffness: Some(4.466e4),
        rolling_friction: 0.0,
    }
}

/// The outlet of a flat floor, centred.
#[derive(Clone, Copy, Debug)]
pub enum Outlet {
    /// Width along x, across the whole depth (y).
    Slot(f64),
    /// Side of a square hole.
    Square(f64),
}

/// A flat-bottomed box x in [0, width], y in [0, depth], floor at z = 0 with
/// a centred outlet closed by a gate until `settle`, a lattice fill of
/// `count` spheres, a sink 5 mm below the floor.
#[derive(Clone, Debug)]
pub struct FlatBox {
    pub name: String,
    pub width: f64,
    pub depth: f64,
    pub outlet: Outlet,
    pub count: usize,
    pub settle: f64,
    pub discharge: f64,
    pub time_step: f64,
    pub seed: u64,
}

impl FlatBox {
    pub(super) fn describe(&self) -> String {
        let outlet = match self.outlet {
            Outlet::Slot(w) => format!("slot {:.1} d", w / D),
            Outlet::Square(s) => format!("square {:.1} d", s / D),
        };
        format!(
            "`beverloo::flat_box` (dem-validate/src/suite/beverloo/scenes.rs): box {:.2} x {:.2} m, {outlet}, \
             {} spheres (lattice fill, seed {}), gate removed at {} s, {} s of discharge, dt {:e} s",
            self.width, self.depth, self.count, self.seed, self.settle, self.discharge, self.time_step
        )
    }
}

/// A floor mesh on the grid `xs` x `ys` at z = 0 without the cell `hole`.
pub(super) fn grid_floor(xs: &[f64], ys: &[f64], hole: (usize, usize)) -> WallShape {
    let vertices = ys
        .iter()
        .flat_map(|&y| xs.iter().map(move |&x| [x, y, 0.0]))
        .collect();
    let n = xs.len() as u32;
    let mut triangles = Vec::new();
    for j in 0..ys.len() - 1 {
        for i in 0..xs.len() - 1 {
            if (i, j) == hole {
                continue;
            }
            let (i, j) = (i as u32, j as u32);
            let (a, b, c, d) = (
                j * n + i,
                j * n + i + 1,
                (j + 1) * n + i + 1,
                (j + 1) * n + i,
            );
            triangles.push([a, b, c]);
            triangles.push([a, c, d]);
        }
    }
    WallShape::Mesh {
        vertices,
        triangles,
    }
}

pub(super) fn plane(name: &str, point: [f64; 3], normal: [f64; 3]) -> Wall {
    Wall {
        name: name.into(),
        shape: WallShape::Plane { point, normal },
        removed_at: None,
        material: None,
        motion: None,
    }
}

/// The scene of a `FlatBox`.
pub fn flat_box(b: &FlatBox) -> Scene {
    let (w, l) = (b.width, b.depth);
    let (x0, x1, y0, y1, xs, ys, hole) = match b.outlet {
        Outlet::Slot(s) => {
            let (x0, x1) = (0.5 * (w - s), 0.5 * (w + s));
            (x0, x1, 0.0, l, vec![0.0, x0, x1, w], vec![0.0, l], (1, 0))
        }
        Outlet::Square(s) => {
            let (x0, x1) = (0.5 * (w - s), 0.5 * (w + s));
            let (y0, y1) = (0.5 * (l - s), 0.5 * (l + s));
            (
                x0,
                x1,
                y0,
                y1,
                vec![0.0, x0, x1, w],
                vec![0.0, y0, y1, l],
                (1, 1),
            )
        }
    };
    Scene {
        name: b.name.clone(),
        description: b.describe(),
        gravity: [0.0, 0.0, -G],
        time_step: Some(b.time_step),
        end_time: round_time(b.settle + b.discharge),
        integrator: Default::default(),
        output: Output {
            interval: 0.01,
            trace_interval: Some(b.settle),
            vtk: None,
            wall_loads: None,
            fields: None,
        },
        materials: vec![sphere_material()],
        contact: ContactModel {
            tangential: TangentialModel::CundallStrack {
                stiffness_ratio: 1.0,
                damping_ratio: 1.0,
            },
            ..ContactModel::default()
        },
        particles: vec![ParticleSource::Lattice {
            count: b.count,
            shape: Some(Shape::Sphere { radius: 0.5 * D }),
            sizes: None,
            material: "sphere".into(),
            region: Region {
                min: [0.0, 0.0, 0.0],
                max: [w, l, 10.0],
            },
            gap: 0.1,
            random_speed: 0.1,
            seed: b.seed,
        }],
        walls: vec![
            plane("x-", [0.0, 0.0, 0.0], [1.0, 0.0, 0.0]),
            plane("x+", [w, 0.0, 0.0], [-1.0, 0.0, 0.0]),
            plane("y-", [0.0, 0.0, 0.0], [0.0, 1.0, 0.0]),
            plane("y+", [0.0, l, 0.0], [0.0, -1.0, 0.0]),
            Wall {
                name: "floor".into(),
                shape: grid_floor(&xs, &ys, hole),
                removed_at: None,
                material: None,
                motion: None,
            },
            Wall {
                name: "gate".into(),
                shape: WallShape::Polygon {
                    vertices: vec![[x0, y0, 0.0], [x1, y0, 0.0], [x1, y1, 0.0], [x0, y1, 0.0]],
                },
                removed_at: Some(b.settle),
                material: None,
                motion: None,
            },
        ],
        sinks: vec![Sink {
            point: [0.0, 0.0, -0.5 * D],
            normal: [0.0, 0.0, 1.0],
        }],
        hopper: None,
        gate: None,
        outside_walls_allowed: false,
        limits: Limits::default(),
        end_when_still: Some(Default::default()),
    }
}

pub(super) fn slot_case(p: &Plan, s: f64, packing: u32) -> (String, FlatBox) {
    let outlet = Outlet::Slot(s * D);
    let name = format!("beverloo/slot-D{s:.1}-p{packing}");
    let b = FlatBox {
        name: name.replace('/', "-"),
        width: p.slot_box.0,
        depth: p.slot_box.1,
        outlet,
        count: p.slot_count,
        settle: p.settle,
        discharge: discharge_time(p, outlet, p.slot_count, p.slot_box.1),
        time_step: p.time_step,
        seed: box_seed(packing),
    };
    (name, b)
}

pub(super) fn square_case(p: &Plan, s: f64, packing: u32) -> (String, FlatBox) {
    let outlet = Outlet::Square(s * D);
    let name = format!("beverloo/square-D{s:.1}-p{packing}");
    let b = FlatBox {
        name: name.replace('/', "-"),
        width: p.square_box,
        depth: p.square_box,
        outlet,
        count: p.square_count,
        settle: p.settle,
        discharge: discharge_time(p, outlet, p.square_count, 0.0),
        time_step: p.time_step,
        seed: box_seed(packing),
    };
    (name, b)
}

/// Spheres for a fill `h` box widths deep (at the sizing solid fraction).
pub(super) fn height_count(p: &Plan, h: f64) -> usize {
    let (w, l) = p.height_box;
    (h * w * w * l * SIZING_SOLID_FRACTION / (PI / 6.0 * D * D * D)).round() as usize
}

pub(super) fn height_case(p: &Plan, h: f64, packing: u32) -> (String, FlatBox) {
    let outlet = Outlet::Slot(p.height_slot * D);
    let name = format!("beverloo/height-H{h:.1}-p{packing}");
    let shallow = height_count(p, p.heights[0]);
    let b = FlatBox {
        name: name.replace('/', "-"),
        width: p.height_box.0,
        depth: p.height_box.1,
        outlet,
        count: height_count(p, h),
        settle: p.settle,
        // Long enough for the shallowest fill to leave, which fixes the window.
        discharge: discharge_time(p, outlet, 2 * shallow, p.height_box.1),
        time_step: p.time_step,
        seed: box_seed(packing),
    };
    (name, b)
}

pub(super) fn read_silo() -> Result<Scene, Failure> {
    let text = std::fs::read_to_string(SILO_FILE).map_err(|e| {
        Failure::BadInput(format!(
            "{SILO_FILE}: cannot read the LIGGGHTS silo scene: {e}\n  fix: run the suite from \
             the repository root (the scene is part of the repository)"
        ))
    })?;
    Ok(Scene::from_ron(&text, SILO_FILE)?)
}

/// The silo scene with the fill seed of `packing` (and, in the quick form,
/// fewer spheres and shorter times).
pub(super) fn silo_case(p: &Plan, packing: u32) -> Result<(String, Scene, String), Failure> {
    let mut scene = read_silo()?;
    let seed = silo_seed(packing);
    let mut origin = format!("`{SILO_FILE}` with fill seed {seed}");
    let Some(ParticleSource::Random {
        count,
        seed: s,
        region,
        ..
    }) = scene.particles.first_mut()
    else {
        return Err(Failure::BadInput(format!(
            "{SILO_FILE}: particles[0] is not the Random fill of the silo\n  fix: restore the \
             file from the repository"
        )));
    };
    *s = seed;
    if let Some((n, top, settle, discharge)) = p.silo {
        *count = n;
        region.max[2] = top;
        scene.end_time = round_time(settle + discharge);
        scene.output.trace_interval = Some(settle);
        for w in &mut scene.walls {
            if w.removed_at.is_some() {
                w.removed_at = Some(settle);
            }
        }
        let _ = write!(
            origin,
            ", quick form: {n} spheres in z < {top} m, plug removed at {settle} s, {discharge} s of discharge"
        );
    }
    scene.name = format!("liggghts-silo-p{packing}");
    Ok((format!("beverloo/silo-p{packing}"), scene, origin))
}

pub(super) fn to_case(name: String, b: &FlatBox, packing: u32) -> Case {
    Case {
        name,
        round: packing,
        origin: b.describe(),
        cost: b.count as f64 * (b.settle + b.discharge) / b.time_step,
        scene: flat_box(b),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_liggghts_silo_scene_loads_with_its_constants() {
        let text = include_str!("../../../../data/scenes/liggghts-silo.ron");
        let scene = Scene::from_ron(text, SILO_FILE).unwrap_or_else(|e| panic!("{e}"));
        let model =
            dem_core::Model::from_scene(&scene, SILO_FILE).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(model.particles.len(), 2000);
        assert_eq!(scene.materials[0], sphere_material());
    }

    #[test]
    fn the_box_scenes_load() {
        let p = plan(&Ctx {
            quick: true,
            report: "/tmp".into(),
            work: "/tmp".into(),
            jobs: 1,
            packings: 1,
            run: false,
        });
        for (_, b) in [
            slot_case(&p, 3.0, 1),
            square_case(&p, 4.0, 1),
            height_case(&p, 2.0, 1),
        ] {
            let scene = flat_box(&b);
            dem_core::Model::from_scene(&scene, "test").unwrap_or_else(|e| panic!("{e}"));
        }
    }
}
