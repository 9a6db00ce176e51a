//! Coarse-grained fields (`run --fields S`, the scene's `output.fields`):
//! every S seconds of simulated time the solid fraction, density, velocity,
//! kinetic and contact stress on a grid over the scene (grain.rs), written
//! as VTK image data `fields/fields_NNNNN.vti` with the index
//! `fields/fields.pvd` (docs/OUTPUT.md, "Coarse-grained fields"). The grid
//! spans the finite walls and every particle's start (poured ones at their
//! entry), widened by the kernel's reach. Frames are whole files, so a
//! checkpoint keeps their list (`FieldProgress`) and a resume writes the same
//! series as a run that never stopped.

pub mod grain;

use super::files::write_whole;
use super::vtk::xml::{self, Appended};
use crate::Failure;
use dem_core::error::Num;
use dem_core::physics::geometry::WallElement;
use dem_core::scene::FieldOutput;
use dem_core::{Backend, Fields, Model};
use grain::{Body, Branch, Grid, Kernel};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

pub const FOLDER: &str = "fields";
pub const INDEX: &str = "fields.pvd";
/// More grid nodes than this is a grid finer than the memory of a frame allows.
pub const MAX_NODES: usize = 8_000_000;

/// The frames written so far: (time, file).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FieldProgress {
    pub frames: Vec<(f64, String)>,
}

/// What the fields need of each particle by id, taken before the backend
/// takes the particles.
pub struct FieldLayout {
    grid: Grid,
    kernel: Kernel,
    mass: Vec<f64>,
    volume: Vec<f64>,
}

impl FieldLayout {
    /// The grid and kernel `asked` gives for `model` (a bad width or a grid
    /// beyond `MAX_NODES` is bad input).
    pub fn of(model: &Model, asked: &FieldOutput) -> Result<FieldLayout, Failure> {
        let n = model.particle_count();
        if n == 0 {
            return Err(Failure::BadInput(format!(
                "{}: output.fields: the scene has no particles to coarse-grain\n  fix: leave fields out",
                model.source
            )));
        }
        let mean_d = 2.0 * model.all_particles().map(|p| p.radius).sum::<f64>() / n as f64;
        let width = asked.width.unwrap_or(mean_d);
        let cell = asked.cell.unwrap_or(width);
        for (what, v) in [("width", width), ("cell", cell)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(Failure::BadInput(format!(
                    "{}: output.fields.{what} {}: give a length in m, e.g. {}",
                    model.source,
                    Num(v),
                    Num(mean_d)
                )));
            }
        }
        let kernel = Kernel::new(width);
        let (lo, hi) = match &asked.region {
            Some(r) => (Vector3::from(r.min), Vector3::from(r.max)),
            None => extent(model),
        };
        if !(0..3).all(|a| hi[a] > lo[a]) {
            return Err(Failure::BadInput(format!(
                "{}: output.fields.region: min must be below max on every axis\n  fix: e.g. region: Some((min: (-0.1, -0.1, 0), max: (0.1, 0.1, 0.2)))",
                model.source
            )));
        }
        let reach = kernel.reach();
        let origin = lo.add_scalar(-reach);
        let dims: Vec<f64> = (0..3)
            .map(|a| ((hi[a] - lo[a] + 2.0 * reach) / cell).ceil() + 1.0)
            .collect();
        let nodes = dims.iter().product::<f64>();
        if nodes > MAX_NODES as f64 {
            return Err(Failure::BadInput(format!(
                "{}: output.fields: a cell of {} m over the scene ({:.3} x {:.3} x {:.3} m) is {nodes:.3e} grid nodes, more than {MAX_NODES}\n  fix: give a larger cell",
                model.source,
                Num(cell),
                hi.x - lo.x,
                hi.y - lo.y,
                hi.z - lo.z
            )));
        }
        let mut mass = vec![0.0; n];
        let mut volume = vec![0.0; n];
        for p in model.all_particles() {
            mass[p.id as usize] = p.mass;
            volume[p.id as usize] = model.shape_of(p).volume();
        }
        Ok(FieldLayout {
            grid: Grid {
                origin,
                cell,
                dims: [dims[0] as usize, dims[1] as usize, dims[2] as usize],
            },
            kernel,
            mass,
            volume,
        })
    }
}

/// The box of the finite walls and every particle's start, m.
fn extent(model: &Model) -> (Vector3<f64>, Vector3<f64>) {
    let mut lo = Vector3::repeat(f64::INFINITY);
    let mut hi = Vector3::repeat(f64::NEG_INFINITY);
    let mut take = |p: &Vector3<f64>, r: f64| {
        lo = lo.inf(&p.add_scalar(-r));
        hi = hi.sup(&p.add_scalar(r));
    };
    for p in model.all_particles() {
        take(&p.position, p.radius);
    }
    for w in &model.walls {
        for e in &w.elements {
            if let WallElement::Polygon { vertices, .. } = e {
                vertices.iter().for_each(|v| take(v, 0.0));
            }
        }
    }
    (lo, hi)
}

/// The fields output of one run.
pub struct FieldFiles {
    dir: PathBuf,
    layout: FieldLayout,
    progress: FieldProgress,
    /// Whether the run has said that the backend gives no contact forces.
    warned: bool,
}

impl FieldFiles {
    /// A fresh output: the folder emptied of an earlier run's frames.
    pub fn create(out: &Path, layout: FieldLayout) -> std::io::Result<FieldFiles> {
        let dir = out.join(FOLDER);
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir)?;
        Ok(FieldFiles {
            dir,
            layout,
            progress: FieldProgress::default(),
            warned: false,
        })
    }

    /// The output as a checkpoint left it: frames written after it removed.
    pub fn reopen(
        out: &Path,
        layout: FieldLayout,
        progress: FieldProgress,
    ) -> std::io::Result<FieldFiles> {
        let dir = out.join(FOLDER);
        std::fs::create_dir_all(&dir)?;
        for f in std::fs::read_dir(&dir)?.flatten() {
            let name = f.file_name().to_string_lossy().into_owned();
            let kept = progress.frames.iter().any(|(_, n)| *n == name);
            if name.starts_with("fields_") && !kept {
                std::fs::remove_file(f.path())?;
            }
        }
        let files = FieldFiles {
            dir,
            layout,
            progress,
            warned: true,
        };
        files.write_index()?;
        Ok(files)
    }

    pub fn progress(&self) -> FieldProgress {
        self.progress.clone()
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The frame of the backend's state now.
    pub fn frame(&mut self, backend: &dyn Backend, model: &Model) -> std::io::Result<()> {
        let s = backend.query(Fields {
            positions: true,
            velocities: true,
            contact_forces: true,
            ..Fields::NONE
        });
        let time = s.summary.time;
        if self.progress.frames.last().is_some_and(|(t, _)| *t == time) {
            return Ok(());
        }
        let l = &self.layout;
        let at: Vec<Vector3<f64>> = s.positions.iter().map(|p| Vector3::from(*p)).collect();
        let bodies: Vec<Body> = (0..s.ids.len())
            .map(|k| {
                let id = s.ids[k] as usize;
                Body {
                    position: at[k],
                    velocity: Vector3::from(s.velocities[k]),
                    mass: l.mass[id],
                    volume: l.volume[id],
                }
            })
            .collect();
        let contacts = s.contact_forces.recorded.then(|| branches(&s, &at, model));
        if contacts.is_none() && !self.warned {
            self.warned = true;
            eprintln!(
                "note: {} gives no contact forces: the fields have no contact stress (run on the CPU backend for it)",
                backend.describe()
            );
        }
        let fields = grain::coarse_grain(&l.grid, &l.kernel, &bodies, contacts.as_deref());
        let name = format!("fields_{:05}.vti", self.progress.frames.len());
        write_whole(
            &self.dir.join(&name),
            &vti(&l.grid, l.kernel.width, time, &fields),
        )?;
        self.progress.frames.push((time, name));
        self.write_index()
    }

    fn write_index(&self) -> std::io::Result<()> {
        let mut x = String::from(
            "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n<Collection>\n",
        );
        for (time, file) in &self.progress.frames {
            x.push_str(&format!(
                "<DataSet timestep=\"{time}\" group=\"\" part=\"0\" file=\"{}\"/>\n",
                xml::escape(file)
            ));
        }
        x.push_str("</Collection>\n</VTKFile>\n");
        write_whole(&self.dir.join(INDEX), x.as_bytes())
    }
}

/// The contacts as branches from each particle's centre to its partner's (a
/// pair counted once, as the force on a) or to the wall's point nearest its
/// centre (the wall at its place at the state's time).
fn branches(s: &dem_core::State, at: &[Vector3<f64>], model: &Model) -> Vec<Branch> {
    let mut by_id = vec![usize::MAX; s.ids.iter().map(|&i| i as usize + 1).max().unwrap_or(0)];
    for (k, &id) in s.ids.iter().enumerate() {
        by_id[id as usize] = k;
    }
    let c = &s.contact_forces;
    let mut out: Vec<Branch> = c
        .pairs
        .iter()
        .filter_map(|p| {
            let (a, b) = (*by_id.get(p.a as usize)?, *by_id.get(p.b as usize)?);
            (a != usize::MAX && b != usize::MAX).then(|| Branch {
                from: at[a],
                to: at[b],
                force: Vector3::from(p.force_on_a),
            })
        })
        .collect();
    let elements: Vec<(usize, &WallElement<f64>)> = model
        .walls
        .iter()
        .enumerate()
        .flat_map(|(w, wall)| wall.elements.iter().map(move |e| (w, e)))
        .collect();
    for (id, hit) in &c.walls {
        let Some(&k) = by_id.get(*id as usize).filter(|k| **k != usize::MAX) else {
            continue;
        };
        let (w, e) = elements[hit.element as usize];
        let point = match model.walls[w].pose_at(s.summary.time) {
            None => e.closest_point(&at[k]).0,
            Some(pose) => pose.point_to_world(&e.closest_point(&pose.to_frame(&at[k])).0),
        };
        out.push(Branch {
            from: at[k],
            to: point,
            force: Vector3::from(hit.force),
        });
    }
    out
}

/// One frame as VTK XML ImageData: point data on the grid's nodes.
fn vti(grid: &Grid, width: f64, time: f64, f: &grain::Fields) -> Vec<u8> {
    let mut a = Appended::default();
    let f32s = |v: &[f64]| v.iter().map(|&x| x as f32).collect::<Vec<_>>();
    let tensors = |m: &[nalgebra::Matrix3<f64>]| {
        m.iter()
            .flat_map(|t| (0..9).map(move |k| t[(k / 3, k % 3)] as f32))
            .collect::<Vec<_>>()
    };
    let mut arrays = vec![
        a.array("solid_fraction", 1, f32s(&f.solid_fraction).into_iter()),
        a.array("density", 1, f32s(&f.density).into_iter()),
        a.array(
            "velocity",
            3,
            f.velocity
                .iter()
                .flat_map(|v| [v.x as f32, v.y as f32, v.z as f32])
                .collect::<Vec<_>>()
                .into_iter(),
        ),
        a.array("kinetic_stress", 9, tensors(&f.kinetic_stress).into_iter()),
    ];
    if let Some(c) = &f.contact_stress {
        let total: Vec<_> = c
            .iter()
            .zip(&f.kinetic_stress)
            .map(|(c, k)| c + k)
            .collect();
        arrays.push(a.array("contact_stress", 9, tensors(c).into_iter()));
        arrays.push(a.array("stress", 9, tensors(&total).into_iter()));
        arrays.push(
            a.array(
                "pressure",
                1,
                total
                    .iter()
                    .map(|t| (t.trace() / 3.0) as f32)
                    .collect::<Vec<_>>()
                    .into_iter(),
            ),
        );
    }
    let [nx, ny, nz] = grid.dims;
    let extent = format!("0 {} 0 {} 0 {}", nx - 1, ny - 1, nz - 1);
    let o = grid.origin;
    let attributes = format!(
        r#"WholeExtent="{extent}" Origin="{} {} {}" Spacing="{h} {h} {h}""#,
        o.x,
        o.y,
        o.z,
        h = grid.cell
    );
    let body = format!(
        "<FieldData>\n{}\n<DataArray type=\"Float64\" Name=\"coarse_graining_width\" NumberOfTuples=\"1\" format=\"ascii\">{width}</DataArray>\n</FieldData>\n<Piece Extent=\"{extent}\">\n<PointData Scalars=\"solid_fraction\" Vectors=\"velocity\">\n{}\n</PointData>\n<CellData/>\n</Piece>\n",
        xml::time_value(time),
        arrays.join("\n")
    );
    xml::file_with("ImageData", &attributes, &body, &a)
}

#[cfg(test)]
mod tests {
    use super::*;
    use dem_core::Backend;
    use dem_cpu::{CpuBackend, CpuOptions};

    /// A bed at rest in a box whose side walls have no friction, on a floor
    /// at z = 0: each particle's contacts carry its weight, so (multiplying
    /// its balance by its height and summing) the contacts' virial, which is
    /// the contact stress integrated over space (grain.rs), has
    /// int sigma_zz dV = sum m_i g z_i exactly; and int rho dV is the mass.
    /// Both force paths: the gather's recorded pairs (Cundall-Strack) and the
    /// pair-once buffer (stick-slip, whose forces ring from step to step by a
    /// few percent: the mean of two steps).
    #[test]
    fn a_settled_beds_stress_integrates_to_the_moment_of_its_weight() {
        for (law, steps) in [
            ("CundallStrack(stiffness_ratio: 0.8, damping_ratio: 0.5)", 1),
            ("StickSlip", 2),
        ] {
            let text = format!(
                r#"Scene(name: "box", gravity: (0, 0, -9.81), end_time: 1.0,
                output: (interval: 0.01, fields: Some((interval: 0.1))),
                materials: [Material(name: "m", density: 2500.0, restitution: 0.3, friction: 0.5,
                    wall_friction: 0.0, stiffness: Normal(1e4))],
                contact: (tangential: {law}),
                particles: [Lattice(count: 150, shape: Sphere(radius: 0.003), material: "m",
                    region: (min: (-0.02, -0.02, 0.0), max: (0.02, 0.02, 0.08)), seed: 1,
                    random_speed: 0.02)],
                walls: [
                    (name: "floor", shape: Plane(point: (0, 0, 0), normal: (0, 0, 1))),
                    (name: "w", shape: Plane(point: (-0.02, 0, 0), normal: (1, 0, 0))),
                    (name: "e", shape: Plane(point: (0.02, 0, 0), normal: (-1, 0, 0))),
                    (name: "s", shape: Plane(point: (0, -0.02, 0), normal: (0, 1, 0))),
                    (name: "n", shape: Plane(point: (0, 0.02, 0), normal: (0, -1, 0))),
                ],
                end_when_still: None)"#
            );
            let model = Model::parse(&text, "box").unwrap();
            let asked = model.output.fields.clone().unwrap();
            let Ok(layout) = FieldLayout::of(&model, &asked) else {
                panic!("the layout of the box")
            };
            let mut b = CpuBackend::<f64>::new(&model, CpuOptions::default()).unwrap();
            b.step((0.8 / model.time_step) as u64).unwrap();
            let (mut virial, mut moment, mut mass) = (0.0, 0.0, 0.0);
            for _ in 0..steps {
                b.step(1).unwrap();
                let s = b.query(Fields {
                    positions: true,
                    velocities: true,
                    contact_forces: true,
                    ..Fields::NONE
                });
                assert!(s.contact_forces.recorded && !s.contact_forces.pairs.is_empty());
                let at: Vec<Vector3<f64>> = s.positions.iter().map(|p| Vector3::from(*p)).collect();
                let bodies: Vec<Body> = (0..s.ids.len())
                    .map(|k| Body {
                        position: at[k],
                        velocity: Vector3::from(s.velocities[k]),
                        mass: layout.mass[s.ids[k] as usize],
                        volume: layout.volume[s.ids[k] as usize],
                    })
                    .collect();
                let contacts = branches(&s, &at, &model);
                let f = grain::coarse_grain(&layout.grid, &layout.kernel, &bodies, Some(&contacts));
                let dv = layout.grid.cell.powi(3);
                virial += f
                    .contact_stress
                    .unwrap()
                    .iter()
                    .map(|t| t[(2, 2)])
                    .sum::<f64>()
                    * dv;
                moment += bodies
                    .iter()
                    .map(|b| b.mass * 9.81 * b.position.z)
                    .sum::<f64>();
                mass +=
                    f.density.iter().sum::<f64>() * dv / bodies.iter().map(|b| b.mass).sum::<f64>();
            }
            let (virial, moment, mass) = (
                virial / steps as f64,
                moment / steps as f64,
                mass / steps as f64,
            );
            eprintln!(
                "{law}: virial / moment {:.5}, mass {mass:.5}",
                virial / moment
            );
            assert!(
                (virial / moment - 1.0).abs() < 0.01,
                "{law}: {virial} against {moment}"
            );
            assert!((mass - 1.0).abs() < 0.01, "{law}: mass {mass}");
        }
    }
}
