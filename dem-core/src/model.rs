//! The checked, expanded model that backends run: every particle listed,
//! every wall broken into elements, every pair's coefficients known.
//! `Model::load` reads a scene file; every problem it finds is a
//! `SceneError` that names the place and the fix.

use crate::contact_law::TangentialModel;
use crate::error::SceneError;
use crate::generate;
use crate::geometry::{polygon_normal, WallElement};
use crate::material::{contact_time, MaterialTable, PairStiffness, Stiffness};
use crate::polyhedron_contact::{polyhedron_polyhedron, polyhedron_sphere, polyhedron_wall, Pose};
use crate::scene::{
    ContactModel, Limits, Output, ParticleSource, PolyhedronContact, Scene, Sink, Vec3, WallShape,
};
use crate::shape::{ParticleShape, ShapeTable};
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use std::path::Path;

/// One particle at the start of a run.
#[derive(Clone, Debug, PartialEq)]
pub struct ParticleInit {
    pub id: u32,
    /// Index into `Model::shapes`.
    pub shape: u32,
    pub material: usize,
    pub mass: f64,
    /// Principal moments of inertia about the centroid, kg m^2 (body frame).
    pub inertia: Vector3<f64>,
    /// Bounding radius of the shape, m.
    pub radius: f64,
    pub position: Vector3<f64>,
    pub velocity: Vector3<f64>,
    pub angular_velocity: Vector3<f64>,
    pub orientation: UnitQuaternion<f64>,
}

/// A wall as elements the contact code can test.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelWall {
    pub name: String,
    pub elements: Vec<WallElement<f64>>,
    pub removed_at: Option<f64>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Model {
    pub name: String,
    /// The file the scene came from (for messages).
    pub source: String,
    pub gravity: Vector3<f64>,
    pub time_step: f64,
    pub end_time: f64,
    pub output: Output,
    pub materials: MaterialTable,
    pub contact: ContactModel,
    /// The distinct particle shapes; particles refer to them by index.
    pub shapes: Vec<ParticleShape>,
    pub particles: Vec<ParticleInit>,
    pub walls: Vec<ModelWall>,
    pub sinks: Vec<Sink>,
    pub limits: Limits,
    /// When the hopper's gate opens, if there is one.
    pub gate_open_time: Option<f64>,
}

/// Fewest time steps per binary contact accepted: below this the explicit
/// scheme misses the restitution badly (docs/PHYSICS.md, "Time step").
pub const MIN_STEPS_PER_CONTACT: f64 = 5.0;

impl Model {
    /// Reads and checks a scene file.
    pub fn load(path: &Path) -> Result<Model, SceneError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| {
            SceneError::new(
                "the file",
                format!("cannot be read: {e}"),
                "check the path and permissions",
            )
            .in_file(&file)
        })?;
        Self::parse(&text, &file)
    }

    /// Parses and checks scene text; `file` names it in messages.
    pub fn parse(text: &str, file: &str) -> Result<Model, SceneError> {
        let scene = Scene::from_ron(text, file)?;
        Self::from_scene(&scene, file)
    }

    pub fn from_scene(scene: &Scene, file: &str) -> Result<Model, SceneError> {
        build(scene, file).map_err(|e| e.in_file(file))
    }

    /// Everything but the particle list: what a backend keeps (the particles
    /// live in the backend's own layout, and a million of them in both forms
    /// would double the memory).
    pub fn without_particles(&self) -> Model {
        Model {
            name: self.name.clone(),
            source: self.source.clone(),
            gravity: self.gravity,
            time_step: self.time_step,
            end_time: self.end_time,
            output: self.output.clone(),
            materials: self.materials.clone(),
            contact: self.contact.clone(),
            shapes: self.shapes.clone(),
            particles: Vec::new(),
            walls: self.walls.clone(),
            sinks: self.sinks.clone(),
            limits: self.limits.clone(),
            gate_open_time: self.gate_open_time,
        }
    }

    /// Total mass of all particles, kg.
    pub fn total_mass(&self) -> f64 {
        self.particles.iter().map(|p| p.mass).sum()
    }

    /// Largest bounding radius of any particle, m.
    pub fn max_radius(&self) -> f64 {
        self.particles.iter().map(|p| p.radius).fold(0.0, f64::max)
    }

    /// The shape of particle `p`.
    pub fn shape_of(&self, p: &ParticleInit) -> &ParticleShape {
        &self.shapes[p.shape as usize]
    }

    /// Whether any particle is a polyhedron.
    pub fn has_polyhedra(&self) -> bool {
        self.shapes.iter().any(|s| s.polyhedron().is_some())
    }
}

fn finite3(v: &Vec3) -> bool {
    v.iter().all(|c| c.is_finite())
}

fn positive(place: &str, v: f64, what: &str) -> Result<(), SceneError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(SceneError::new(
            place,
            format!("{v} must be positive"),
            what,
        ))
    }
}

fn build(scene: &Scene, file: &str) -> Result<Model, SceneError> {
    positive(
        "time_step",
        scene.time_step,
        "give the time step in s, e.g. 1e-5",
    )?;
    positive("end_time", scene.end_time, "give the simulated time in s")?;
    positive(
        "output.interval",
        scene.output.interval,
        "give the output interval in s, e.g. 0.01",
    )?;
    if let Some(t) = scene.output.trace_interval {
        positive(
            "output.trace_interval",
            t,
            "give the trace interval in s, or leave it out",
        )?;
    }
    if !finite3(&scene.gravity) {
        return Err(SceneError::new(
            "gravity",
            "has a non-finite component",
            "give gravity in m/s^2, e.g. (0, 0, -9.81)",
        ));
    }
    positive(
        "limits.max_overlap",
        scene.limits.max_overlap,
        "give the largest overlap as a fraction of the radius, e.g. 0.1",
    )?;
    positive(
        "limits.max_energy_growth",
        scene.limits.max_energy_growth,
        "give a fraction, e.g. 0.05",
    )?;
    if let TangentialModel::CundallStrack {
        stiffness_ratio,
        damping_ratio,
    } = scene.contact.tangential
    {
        positive(
            "contact.tangential.stiffness_ratio",
            stiffness_ratio,
            "K_t / K_n, e.g. 1.0 as in LIGGGHTS hooke, or 2/7",
        )?;
        if !(damping_ratio.is_finite() && damping_ratio >= 0.0) {
            return Err(SceneError::new(
                "contact.tangential.damping_ratio",
                format!("{damping_ratio} must be zero or positive"),
                "C_t / C_n, e.g. 1.0",
            ));
        }
    }

    // Materials.
    if scene.materials.is_empty() {
        return Err(SceneError::new(
            "materials",
            "no material is given",
            "add at least one Material(...)",
        ));
    }
    for (i, m) in scene.materials.iter().enumerate() {
        let at = |field: &str| format!("materials[{i}] ('{}').{field}", m.name);
        positive(
            &at("density"),
            m.density,
            "give the density in kg/m^3, e.g. 1600",
        )?;
        if !(m.restitution > 0.0 && m.restitution <= 1.0) {
            return Err(SceneError::new(
                at("restitution"),
                format!("{} is outside (0, 1]", m.restitution),
                "give a coefficient of restitution between 0 (exclusive) and 1, e.g. 0.4",
            ));
        }
        for (field, v) in [
            ("friction", m.friction),
            ("wall_friction", m.wall_friction),
            ("rolling_friction", m.rolling_friction),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(SceneError::new(
                    at(field),
                    format!("{v} must be zero or positive"),
                    "give a friction coefficient, e.g. 0.3",
                ));
            }
        }
        match m.stiffness {
            Stiffness::Normal(k) => positive(
                &at("stiffness"),
                k,
                "give Normal(K_n) in N/m, e.g. Normal(3.2e5)",
            )?,
            Stiffness::ContactTime(t) => positive(
                &at("stiffness"),
                t,
                "give ContactTime(t_c) in s, e.g. ContactTime(1e-4)",
            )?,
        }
        if scene.materials[..i].iter().any(|o| o.name == m.name) {
            return Err(SceneError::new(
                at("name"),
                "is used twice",
                "give each material its own name",
            ));
        }
    }
    let materials = MaterialTable::new(scene.materials.clone())
        .map_err(|e| SceneError::new("materials", e.0, "see docs/PHYSICS.md, Coefficients"))?;

    // Walls (the hopper's first, then the scene's own).
    let mut wall_specs = Vec::new();
    let mut sinks = scene.sinks.clone();
    let mut sources: Vec<(String, ParticleSource)> = Vec::new();
    let mut gate_open_time = None;
    if let Some(h) = &scene.hopper {
        h.check().map_err(|(field, problem, fix)| {
            SceneError::new(format!("hopper.{field}"), problem, fix)
        })?;
        let g = Vector3::from(scene.gravity);
        if g.norm() == 0.0 || g.x != 0.0 || g.y != 0.0 || g.z > 0.0 {
            return Err(SceneError::new(
                "gravity",
                "the hopper is built with z up, but gravity is not along -z",
                "give gravity as (0, 0, -9.81)",
            ));
        }
        let parts = h.build();
        wall_specs.extend(parts.walls.into_iter().map(|w| ("hopper".to_string(), w)));
        sinks.push(parts.sink);
        sources.push(("hopper.fill".into(), parts.fill));
        gate_open_time = Some(h.gate_open_time);
    }
    wall_specs.extend(
        scene
            .walls
            .iter()
            .enumerate()
            .map(|(i, w)| (format!("walls[{i}]"), w.clone())),
    );
    let mut walls = Vec::new();
    for (place, w) in &wall_specs {
        walls.push(build_wall(place, w)?);
    }
    for (i, s) in sinks.iter().enumerate() {
        let n = Vector3::from(s.normal);
        if !(finite3(&s.point) && n.norm() > 0.0 && n.norm().is_finite()) {
            return Err(SceneError::new(
                format!("sinks[{i}]"),
                "needs a finite point and a non-zero normal",
                "e.g. Sink(point: (0, 0, 0.27), normal: (0, 0, 1))",
            ));
        }
    }
    let sinks = sinks
        .into_iter()
        .map(|s| Sink {
            point: s.point,
            normal: Vector3::from(s.normal).normalize().into(),
        })
        .collect();
    let elements: Vec<WallElement<f64>> = walls
        .iter()
        .flat_map(|w| w.elements.iter().cloned())
        .collect();

    // Particles.
    sources.extend(
        scene
            .particles
            .iter()
            .enumerate()
            .map(|(i, p)| (format!("particles[{i}]"), p.clone())),
    );
    let gravity = Vector3::from(scene.gravity);
    let mut particles = Vec::new();
    let mut shapes = ShapeTable::default();
    // Shape files are found relative to the scene file.
    let dir = Path::new(file).parent().unwrap_or(Path::new("."));
    for (place, source) in &sources {
        add_particles(
            place,
            source,
            &materials,
            &mut shapes,
            dir,
            &gravity,
            &elements,
            &mut particles,
        )?;
    }
    let shapes = shapes.shapes;
    check_shape_capacity(&shapes, &scene.contact)?;
    check_no_overlaps(&particles, &shapes, &walls)?;
    check_time_step(scene.time_step, &materials, &particles, &scene.contact)?;

    Ok(Model {
        name: scene.name.clone(),
        source: String::new(),
        gravity,
        time_step: scene.time_step,
        end_time: scene.end_time,
        output: scene.output.clone(),
        materials,
        contact: scene.contact.clone(),
        shapes,
        particles,
        walls,
        sinks,
        limits: scene.limits.clone(),
        gate_open_time,
    })
}

fn build_wall(place: &str, w: &crate::scene::Wall) -> Result<ModelWall, SceneError> {
    let name = if w.name.is_empty() {
        place.to_string()
    } else {
        format!("{place} '{}'", w.name)
    };
    if let Some(t) = w.removed_at {
        if !(t.is_finite() && t >= 0.0) {
            return Err(SceneError::new(
                format!("{name}.removed_at"),
                format!("{t} is not a time"),
                "give the time in s at which the wall is taken away",
            ));
        }
    }
    let vecs =
        |vs: &[Vec3]| -> Vec<Vector3<f64>> { vs.iter().map(|v| Vector3::from(*v)).collect() };
    let elements = match &w.shape {
        WallShape::Plane { point, normal } => {
            let n = Vector3::from(*normal);
            if !(finite3(point) && n.norm() > 0.0 && n.norm().is_finite()) {
                return Err(SceneError::new(
                    format!("{name}.shape"),
                    "a plane needs a finite point and a non-zero normal",
                    "e.g. Plane(point: (0, 0, 0), normal: (0, 0, 1))",
                ));
            }
            vec![WallElement::Plane {
                point: Vector3::from(*point),
                normal: n.normalize(),
            }]
        }
        WallShape::Polygon { vertices } => {
            let vs = vecs(vertices);
            check_polygon(&format!("{name}.shape.vertices"), &vs)?;
            vec![WallElement::polygon(vs).expect("checked")]
        }
        WallShape::Mesh {
            vertices,
            triangles,
        } => {
            let vs = vecs(vertices);
            if triangles.is_empty() {
                return Err(SceneError::new(
                    format!("{name}.shape.triangles"),
                    "the mesh has no triangles",
                    "list triangles as index triples, e.g. [(0, 1, 2)]",
                ));
            }
            let mut elements = Vec::with_capacity(triangles.len());
            for (t, tri) in triangles.iter().enumerate() {
                let at = format!("{name}.shape.triangles[{t}]");
                let mut corners = Vec::with_capacity(3);
                for &k in tri {
                    let v = vs.get(k as usize).ok_or_else(|| {
                        SceneError::new(
                            &at,
                            format!(
                                "vertex index {k} is out of range (the mesh has {} vertices)",
                                vs.len()
                            ),
                            "index vertices from 0",
                        )
                    })?;
                    corners.push(*v);
                }
                check_polygon(&at, &corners)?;
                elements.push(WallElement::polygon(corners).expect("checked"));
            }
            elements
        }
    };
    Ok(ModelWall {
        name,
        elements,
        removed_at: w.removed_at,
    })
}

/// A polygon must be finite, planar and convex, with at least 3 vertices.
fn check_polygon(place: &str, vs: &[Vector3<f64>]) -> Result<(), SceneError> {
    if vs.len() < 3 || vs.iter().any(|v| !v.iter().all(|c| c.is_finite())) {
        return Err(SceneError::new(
            place,
            "a polygon needs at least 3 finite vertices",
            "list the corners in order",
        ));
    }
    let n = polygon_normal(vs).ok_or_else(|| {
        SceneError::new(
            place,
            "the vertices span no area (they lie on a line or coincide)",
            "give corners that enclose an area",
        )
    })?;
    let scale = vs.iter().map(|v| (v - vs[0]).norm()).fold(0.0, f64::max);
    for (k, v) in vs.iter().enumerate() {
        if ((v - vs[0]).dot(&n)).abs() > 1e-9 * scale.max(1.0) {
            return Err(SceneError::new(
                format!("{place}[{k}]"),
                "is off the plane of the other vertices",
                "a polygon wall must be flat: split it into triangles (a Mesh) if it is not",
            ));
        }
    }
    for i in 0..vs.len() {
        let (a, b, c) = (vs[i], vs[(i + 1) % vs.len()], vs[(i + 2) % vs.len()]);
        if (b - a).cross(&(c - b)).dot(&n) < -1e-12 * scale * scale {
            return Err(SceneError::new(
                format!("{place}[{}]", (i + 1) % vs.len()),
                "the polygon is not convex here",
                "list the corners of a convex polygon in order, or use a Mesh",
            ));
        }
    }
    Ok(())
}

fn material_index(place: &str, name: &str, materials: &MaterialTable) -> Result<usize, SceneError> {
    materials.index_of(name).ok_or_else(|| {
        let known: Vec<&str> = materials
            .materials
            .iter()
            .map(|m| m.name.as_str())
            .collect();
        SceneError::new(
            format!("{place}.material"),
            format!("'{name}' is not a material of this scene"),
            format!("use one of: {}", known.join(", ")),
        )
    })
}

#[allow(clippy::too_many_arguments)]
fn add_particles(
    place: &str,
    source: &ParticleSource,
    materials: &MaterialTable,
    shapes: &mut ShapeTable,
    dir: &Path,
    gravity: &Vector3<f64>,
    walls: &[WallElement<f64>],
    out: &mut Vec<ParticleInit>,
) -> Result<(), SceneError> {
    let (shape, seed) = match source {
        ParticleSource::Particle { shape, .. } => (shape, 0),
        ParticleSource::Lattice { shape, seed, .. }
        | ParticleSource::Random { shape, seed, .. } => (shape, *seed),
    };
    let shape_id = shapes.index_of(shape, place, dir)?;
    let resolved = shapes.shapes[shape_id as usize].clone();
    let r = resolved.bounding_radius();
    // Generated polyhedra get random orientations (a packing of aligned
    // polyhedra is not what a fill gives); spheres keep the identity.
    let mut turns = crate::rng::SplitMix64::new(seed ^ 0x005E_ED0F_0A1E_17A7);
    let mut random_turn = move || {
        if resolved.polyhedron().is_some() {
            turns.unit_quaternion()
        } else {
            UnitQuaternion::identity()
        }
    };
    let shape = shapes.shapes[shape_id as usize].clone();
    let mut push = |material: usize,
                    p: Vector3<f64>,
                    v: Vector3<f64>,
                    w: Vector3<f64>,
                    q: UnitQuaternion<f64>| {
        let mass = materials.materials[material].density * shape.volume();
        out.push(ParticleInit {
            id: out.len() as u32,
            shape: shape_id,
            material,
            mass,
            inertia: mass * shape.inertia_per_mass(),
            radius: shape.bounding_radius(),
            position: p,
            velocity: v,
            angular_velocity: w,
            // The scene gives the orientation of the frame the shape was written in.
            orientation: q * shape.body_to_input(),
        });
    };
    match source {
        ParticleSource::Particle {
            shape,
            material,
            position,
            velocity,
            angular_velocity,
            orientation,
        } => {
            let _ = shape;
            let m = material_index(place, material, materials)?;
            for (field, v) in [
                ("position", position),
                ("velocity", velocity),
                ("angular_velocity", angular_velocity),
            ] {
                if !finite3(v) {
                    return Err(SceneError::new(
                        format!("{place}.{field}"),
                        "has a non-finite component",
                        "give three finite numbers",
                    ));
                }
            }
            let q = Quaternion::new(
                orientation[0],
                orientation[1],
                orientation[2],
                orientation[3],
            );
            if !(q.norm() > 0.0 && q.norm().is_finite()) {
                return Err(SceneError::new(
                    format!("{place}.orientation"),
                    "is not a rotation",
                    "give a unit quaternion (w, x, y, z), e.g. (1, 0, 0, 0)",
                ));
            }
            push(
                m,
                Vector3::from(*position),
                Vector3::from(*velocity),
                Vector3::from(*angular_velocity),
                UnitQuaternion::new_normalize(q),
            );
        }
        ParticleSource::Lattice {
            count,
            shape,
            material,
            region,
            gap,
            random_speed,
            seed,
        } => {
            let _ = shape;
            let m = material_index(place, material, materials)?;
            check_region(place, region)?;
            if !(gap.is_finite() && *gap >= 0.0) {
                return Err(SceneError::new(
                    format!("{place}.gap"),
                    format!("{gap} must be zero or positive"),
                    "give the gap as a fraction of the diameter, e.g. 0.1",
                ));
            }
            if !(random_speed.is_finite() && *random_speed >= 0.0) {
                return Err(SceneError::new(
                    format!("{place}.random_speed"),
                    format!("{random_speed} must be zero or positive"),
                    "give a speed in m/s, e.g. 0.1",
                ));
            }
            let placed = generate::lattice(
                *count,
                r,
                region,
                *gap,
                *random_speed,
                *seed,
                gravity,
                walls,
            )
            .map_err(|n| {
                SceneError::new(
                    format!("{place}.count"),
                    format!("only {n} of {count} particles fit in the region at this spacing"),
                    "enlarge the region, lower the count or the gap",
                )
            })?;
            for (p, v) in placed {
                push(m, p, v, Vector3::zeros(), random_turn());
            }
        }
        ParticleSource::Random {
            count,
            shape,
            material,
            region,
            seed,
        } => {
            let _ = shape;
            let m = material_index(place, material, materials)?;
            check_region(place, region)?;
            let placed = generate::random(*count, r, region, *seed, walls).map_err(|n| {
                SceneError::new(format!("{place}.count"), format!("only {n} of {count} particles found room (random placement jams near 38 % solids)"), "enlarge the region or use Lattice")
            })?;
            for (p, v) in placed {
                push(m, p, v, Vector3::zeros(), random_turn());
            }
        }
    }
    Ok(())
}

fn check_region(place: &str, region: &crate::scene::Region) -> Result<(), SceneError> {
    if !finite3(&region.min)
        || !finite3(&region.max)
        || (0..3).any(|k| region.max[k] <= region.min[k])
    {
        return Err(SceneError::new(
            format!("{place}.region"),
            "min must be below max on every axis",
            "e.g. Region(min: (0, 0, 0), max: (0.1, 0.1, 0.2))",
        ));
    }
    Ok(())
}

/// Overlap accepted at the start, as a fraction of the radius: resting
/// contacts (a bed saved settled) are fine, anything larger is a mistake.
pub const START_OVERLAP_TOLERANCE: f64 = 1e-3;

/// Particles must start apart and inside the walls.
fn check_no_overlaps(
    particles: &[ParticleInit],
    shapes: &[ParticleShape],
    walls: &[ModelWall],
) -> Result<(), SceneError> {
    let rmax = particles.iter().map(|p| p.radius).fold(0.0, f64::max);
    if particles.is_empty() {
        return Ok(());
    }
    // Cells of the largest diameter, as (cell key, index) sorted by key: 16 bytes a
    // particle, so that checking a million particles costs little memory.
    let cell = 2.0 * rmax;
    let key = |p: &Vector3<f64>, d: [i64; 3]| -> u64 {
        let c = [p.x, p.y, p.z].map(|x| (x / cell).floor() as i64);
        // 21 bits per axis (wrapping): a collision only adds candidates, never misses one.
        let k = |a: usize| ((c[a] + d[a]) as u64) & 0x1F_FFFF;
        (k(0) << 42) | (k(1) << 21) | k(2)
    };
    let mut cells: Vec<(u64, u32)> = particles
        .iter()
        .enumerate()
        .map(|(i, p)| (key(&p.position, [0; 3]), i as u32))
        .collect();
    cells.sort_unstable();
    for (i, p) in particles.iter().enumerate() {
        for d in 0..27i64 {
            let k = key(&p.position, [d % 3 - 1, (d / 3) % 3 - 1, d / 9 - 1]);
            let from = cells.partition_point(|c| c.0 < k);
            for &(ck, j) in &cells[from..] {
                if ck != k {
                    break;
                }
                let j = j as usize;
                if j <= i {
                    continue;
                }
                let q = &particles[j];
                if (p.position - q.position).norm() >= p.radius + q.radius {
                    continue;
                }
                let overlap = start_overlap(p, q, shapes);
                let tolerance = START_OVERLAP_TOLERANCE * p.radius.min(q.radius);
                if overlap > tolerance {
                    return Err(SceneError::new(
                        format!(
                            "particles {i} and {j} (in the order listed, generated ones included)"
                        ),
                        format!(
                            "start overlapping by {:.3e} m at ({:.4}, {:.4}, {:.4})",
                            overlap, p.position.x, p.position.y, p.position.z
                        ),
                        "move them apart: particles must not touch at the start",
                    ));
                }
            }
        }
    }
    drop(cells);
    for (i, p) in particles.iter().enumerate() {
        let shape = &shapes[p.shape as usize];
        let tolerance = START_OVERLAP_TOLERANCE * p.radius;
        for w in walls.iter().filter(|w| w.removed_at != Some(0.0)) {
            for e in &w.elements {
                let d = e.distance(&p.position);
                if d < 0.0 || (d < p.radius && wall_overlap(p, shape, e) > tolerance) {
                    let what = if d < 0.0 {
                        "starts outside"
                    } else {
                        "starts overlapping"
                    };
                    return Err(SceneError::new(
                        format!("particle {i} (in the order listed, generated ones included)"),
                        format!(
                            "{what} wall {} at ({:.4}, {:.4}, {:.4})",
                            w.name, p.position.x, p.position.y, p.position.z
                        ),
                        "move the particle inside the walls, clear of them by its radius",
                    ));
                }
            }
        }
    }
    Ok(())
}

/// The separating-axis rule works in fixed-size buffers (as the GPU shader will).
fn check_shape_capacity(
    shapes: &[ParticleShape],
    contact: &ContactModel,
) -> Result<(), SceneError> {
    if contact.polyhedra != PolyhedronContact::SeparatingAxis {
        return Ok(());
    }
    for (k, s) in shapes.iter().enumerate() {
        if let Some(p) = s.polyhedron() {
            if !crate::polyhedron_contact::fits(&p.geometry) {
                return Err(SceneError::new(
                    format!("particle shape {k} (in the order the sources first use them)"),
                    format!(
                        "has {} corners (or a face of more than {} corners): the separating-axis rule takes at most {}",
                        p.geometry.vertices.len(),
                        crate::polyhedron_contact::MAX_FACE_VERTICES,
                        crate::polyhedron_contact::MAX_VERTICES
                    ),
                    "simplify the shape, or set contact: (polyhedra: Exact)",
                ));
            }
        }
    }
    Ok(())
}

/// How deep two particles overlap at the start (0 if apart), by the fast
/// contact rule of docs/PHYSICS.md.
fn start_overlap(p: &ParticleInit, q: &ParticleInit, shapes: &[ParticleShape]) -> f64 {
    let pose = |x: &ParticleInit| Pose::new(x.position, &x.orientation);
    let depth = match (&shapes[p.shape as usize], &shapes[q.shape as usize]) {
        (ParticleShape::Sphere { radius: a }, ParticleShape::Sphere { radius: b }) => {
            return (a + b - (p.position - q.position).norm()).max(0.0)
        }
        (ParticleShape::Polyhedron(a), ParticleShape::Polyhedron(b)) => {
            polyhedron_polyhedron(&a.geometry, &pose(p), &b.geometry, &pose(q))
        }
        (ParticleShape::Polyhedron(a), ParticleShape::Sphere { radius }) => {
            polyhedron_sphere(&a.geometry, &pose(p), &q.position, *radius)
        }
        (ParticleShape::Sphere { radius }, ParticleShape::Polyhedron(b)) => {
            polyhedron_sphere(&b.geometry, &pose(q), &p.position, *radius)
        }
    };
    depth.map_or(0.0, |m| m.overlap)
}

/// How deep a particle overlaps a wall element at the start (0 if apart).
fn wall_overlap(p: &ParticleInit, shape: &ParticleShape, e: &WallElement<f64>) -> f64 {
    match shape {
        ParticleShape::Sphere { radius } => (radius - e.distance(&p.position)).max(0.0),
        ParticleShape::Polyhedron(poly) => {
            polyhedron_wall(&poly.geometry, &Pose::new(p.position, &p.orientation), e)
                .map_or(0.0, |m| m.overlap)
        }
    }
}

/// The step must resolve the shortest binary contact of the scene.
fn check_time_step(
    dt: f64,
    materials: &MaterialTable,
    particles: &[ParticleInit],
    _contact: &ContactModel,
) -> Result<(), SceneError> {
    let lightest: Vec<Option<f64>> = (0..materials.len())
        .map(|m| {
            particles
                .iter()
                .filter(|p| p.material == m)
                .map(|p| p.mass)
                .reduce(f64::min)
        })
        .collect();
    let mut worst: Option<(f64, String)> = None;
    let mut consider = |tc: f64, what: String| {
        if worst.as_ref().is_none_or(|(t, _)| tc < *t) {
            worst = Some((tc, what));
        }
    };
    for a in 0..materials.len() {
        let Some(ma) = lightest[a] else { continue };
        let e = materials.materials[a].restitution;
        let wall = materials.wall(a);
        consider(
            contact_time(wall.normal_stiffness(ma), ma, e),
            format!("'{}' on a wall", materials.materials[a].name),
        );
        for (b, mb) in lightest.iter().enumerate().skip(a) {
            let Some(mb) = *mb else { continue };
            let pair = materials.pair(a, b);
            let m_eff = ma * mb / (ma + mb);
            let e_pair = 0.5 * (e + materials.materials[b].restitution);
            let tc = match pair.stiffness {
                PairStiffness::Fixed(k) => contact_time(k, m_eff, e_pair),
                PairStiffness::PerEffectiveMass(_) => {
                    contact_time(pair.normal_stiffness(m_eff), m_eff, e_pair)
                }
            };
            consider(
                tc,
                format!(
                    "'{}' on '{}'",
                    materials.materials[a].name, materials.materials[b].name
                ),
            );
        }
    }
    if let Some((tc, what)) = worst {
        if dt * MIN_STEPS_PER_CONTACT > tc {
            return Err(SceneError::new(
                "time_step",
                format!("{dt:e} s resolves the contact of {what} (t_c = {tc:.3e} s) in only {:.1} steps", tc / dt),
                format!("use a time step of at most {:.2e} s (t_c / 10), or soften the stiffness", tc / 10.0),
            ));
        }
    }
    Ok(())
}
