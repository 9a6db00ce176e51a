//! ParaView output (`run --vtk S`, the scene's `output.vtk`): every S seconds
//! of simulated time a frame in `<out>/vtk/`, the particles as
//! `particles_NNNNN.vtu` (particles.rs), the walls as `walls_NNNNN.vtp`
//! (walls.rs; a new file only when the walls in place change, a gate's
//! removal), and `run.pvd`, the index ParaView opens, rewritten whole at each
//! frame (beside and renamed: a killed run leaves a readable index). The
//! frame count, the index and the flow-pattern tags are kept in a checkpoint
//! (`VtkProgress`), so a resumed run overwrites the frames after it and
//! indexes the same series as a run that never stopped. docs/OUTPUT.md says
//! how to open it.

mod particles;
mod walls;
pub(super) mod xml;

use super::files::write_whole;
use crate::suite::flow_pattern::initial_layers;
use dem_core::physics::shape::ParticleShape;
use dem_core::{Backend, Fields, Model, State};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The folder in the run's output folder.
pub const FOLDER: &str = "vtk";
/// The index ParaView opens.
pub const INDEX: &str = "run.pvd";

/// What each particle keeps through a run, by id.
pub struct ParticleTable {
    pub shape: Vec<u32>,
    pub material: Vec<u32>,
    /// The bounding radius (a sphere's radius).
    pub radius: Vec<f64>,
}

impl ParticleTable {
    /// Every particle the run will have: those there at the start and those
    /// a `Pour` brings in later.
    fn of(model: &Model) -> ParticleTable {
        let n = model
            .all_particles()
            .map(|p| p.id as usize + 1)
            .max()
            .unwrap_or(0);
        let mut t = ParticleTable {
            shape: vec![0; n],
            material: vec![0; n],
            radius: vec![0.0; n],
        };
        for p in model.all_particles() {
            let i = p.id as usize;
            t.shape[i] = p.shape;
            t.material[i] = p.material as u32;
            t.radius[i] = p.radius;
        }
        t
    }
}

/// The flow-pattern tags of each particle (by id): its initial layer
/// (`flow_pattern::initial_layers`, -1 for none) and its position when they
/// were taken: at the start, and again at the gate opening, the moment the
/// flow-pattern analysis tags at.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Tags {
    pub time: f64,
    pub layer: Vec<i8>,
    pub position: Vec<[f32; 3]>,
}

/// One frame in the index.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Entry {
    pub step: u64,
    pub time: f64,
    pub particles: String,
    pub walls: String,
}

/// What a checkpoint keeps of the VTK output.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct VtkProgress {
    pub entries: Vec<Entry>,
    /// The fingerprint of the walls last written (walls.rs).
    pub walls_print: Option<u64>,
    pub tags: Tags,
}

/// What the frames need of the scene's particles, taken before the backend
/// takes them.
pub struct Layout {
    table: ParticleTable,
    shapes: Vec<ParticleShape>,
    material_names: Vec<String>,
    extent: walls::Extent,
    point_data: bool,
}

impl Layout {
    pub fn of(model: &Model) -> Layout {
        Layout {
            table: ParticleTable::of(model),
            shapes: model.shapes.clone(),
            material_names: model
                .materials
                .materials
                .iter()
                .map(|m| m.name.clone())
                .collect(),
            extent: walls::Extent::of(model),
            point_data: model.shapes.iter().all(|s| s.polyhedron().is_none()),
        }
    }
}

/// The VTK output of one run.
pub struct Vtk {
    dir: PathBuf,
    layout: Layout,
    progress: VtkProgress,
    /// Bytes, seconds, particles and frames this process wrote, for the last line.
    written: (u64, f64, u64, u64),
}

impl Vtk {
    /// A fresh output: the folder emptied of an earlier run's frames.
    pub fn create(out: &Path, layout: Layout) -> std::io::Result<Vtk> {
        let dir = out.join(FOLDER);
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir)?;
        let n = layout.table.radius.len();
        let tags = Tags {
            time: 0.0,
            layer: vec![-1; n],
            position: vec![[f32::NAN; 3]; n],
        };
        let progress = VtkProgress {
            entries: Vec::new(),
            walls_print: None,
            tags,
        };
        Ok(Self::with(dir, layout, progress))
    }

    /// The output as a checkpoint left it: frames written after it removed.
    pub fn reopen(out: &Path, layout: Layout, progress: VtkProgress) -> std::io::Result<Vtk> {
        let dir = out.join(FOLDER);
        std::fs::create_dir_all(&dir)?;
        let kept: std::collections::HashSet<&str> = progress
            .entries
            .iter()
            .flat_map(|e| [e.particles.as_str(), e.walls.as_str()])
            .collect();
        for f in std::fs::read_dir(&dir)?.flatten() {
            let name = f.file_name().to_string_lossy().into_owned();
            let frame = name.starts_with("particles_")
                || name.starts_with("walls_")
                || name.ends_with(".writing");
            if frame && !kept.contains(name.as_str()) {
                std::fs::remove_file(f.path())?;
            }
        }
        let v = Self::with(dir, layout, progress);
        v.write_index()?;
        Ok(v)
    }

    fn with(dir: PathBuf, layout: Layout, progress: VtkProgress) -> Vtk {
        Vtk {
            dir,
            layout,
            progress,
            written: (0, 0.0, 0, 0),
        }
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }

    pub fn progress(&self) -> VtkProgress {
        self.progress.clone()
    }

    /// Tags every particle of `backend` by its layer and position now.
    pub fn tag(&mut self, backend: &dyn Backend) {
        let s = backend.query(Fields {
            positions: true,
            ..Fields::NONE
        });
        let tags = &mut self.progress.tags;
        tags.time = s.summary.time;
        tags.layer.iter_mut().for_each(|l| *l = -1);
        for (k, layer) in initial_layers(&s.positions).into_iter().enumerate() {
            let id = s.ids[k] as usize;
            tags.layer[id] = layer as i8;
            tags.position[id] = s.positions[k].map(|c| c as f32);
        }
    }

    /// Writes the frame of the backend's state now (once per step).
    pub fn frame(&mut self, backend: &dyn Backend, model: &Model) -> std::io::Result<()> {
        let started = Instant::now();
        let s: State = backend.query(Fields::ALL);
        let (step, time) = (s.summary.steps, s.summary.time);
        if self.progress.entries.last().is_some_and(|e| e.step == step) {
            return Ok(());
        }
        let k = self.progress.entries.len();
        let particles = format!("particles_{k:05}.vtu");
        let bytes = particles::file(&particles::Frame {
            state: &s,
            table: &self.layout.table,
            shapes: &self.layout.shapes,
            material_names: &self.layout.material_names,
            tags: &self.progress.tags,
            point_data: self.layout.point_data,
        });
        write_whole(&self.dir.join(&particles), &bytes)?;
        let mut size = bytes.len() as u64;
        let outlines = walls::outlines_at(model, time, &self.layout.extent);
        let print = walls::fingerprint(&outlines);
        let walls = match self.progress.entries.last() {
            Some(e) if self.progress.walls_print == Some(print) => e.walls.clone(),
            _ => {
                let name = format!("walls_{k:05}.vtp");
                let bytes = walls::file(model, time, &outlines);
                write_whole(&self.dir.join(&name), &bytes)?;
                size += bytes.len() as u64;
                self.progress.walls_print = Some(print);
                name
            }
        };
        self.progress.entries.push(Entry {
            step,
            time,
            particles,
            walls,
        });
        self.write_index()?;
        self.written.0 += size;
        self.written.1 += started.elapsed().as_secs_f64();
        self.written.2 += s.ids.len() as u64;
        self.written.3 += 1;
        Ok(())
    }

    /// The .pvd index of every frame so far: part 0 the particles, part 1 the walls.
    fn write_index(&self) -> std::io::Result<()> {
        let mut x = String::from(
            "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n<Collection>\n",
        );
        for e in &self.progress.entries {
            for (part, file) in [(0, &e.particles), (1, &e.walls)] {
                x.push_str(&format!(
                    "<DataSet timestep=\"{}\" group=\"\" part=\"{part}\" file=\"{}\"/>\n",
                    e.time,
                    xml::escape(file)
                ));
            }
        }
        x.push_str("</Collection>\n</VTKFile>\n");
        write_whole(&self.dir.join(INDEX), x.as_bytes())
    }

    /// A line for the end of the run: frames, size, time per frame.
    pub fn report(&self) -> Option<String> {
        let frames = self.progress.entries.len();
        let (bytes, seconds, particles, written) = self.written;
        (particles > 0).then(|| {
            format!(
                "wrote {frames} VTK frames into {} ({:.0} bytes per particle per frame, {:.1} ms per frame written here)",
                self.dir.display(),
                bytes as f64 / particles as f64,
                1e3 * seconds / written.max(1) as f64,
            )
        })
    }
}
