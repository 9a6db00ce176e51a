//! The scene file format (RON, SI units: m, kg, s, N). A scene is what a user
//! writes; `Model::from_scene` turns it into the checked, expanded model that
//! backends run.

pub mod generate;
pub mod hopper;
pub mod shape_files;

use crate::physics::contact_law::{NormalModel, TangentialModel};
pub use crate::physics::integrator::Integrator;
use crate::physics::material::Material;
pub use crate::physics::polyhedron::PlatonicSolid;
pub use crate::physics::wall_motion::WallMotion;
use serde::{Deserialize, Serialize};

pub type Vec3 = [f64; 3];

/// A whole simulation as written in a `.ron` file.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    pub name: String,
    #[serde(default)]
    pub description: String,
    /// m/s^2.
    pub gravity: Vec3,
    /// s. Left out, the step is chosen from the shortest contact
    /// (`model::time_step`, docs/PHYSICS.md "Time step"). Written as a plain
    /// number (`time_step: 1e-5`), not `Some(1e-5)`.
    #[serde(
        default,
        deserialize_with = "plain_option::deserialize",
        serialize_with = "plain_option::serialize",
        skip_serializing_if = "Option::is_none"
    )]
    pub time_step: Option<f64>,
    /// s.
    pub end_time: f64,
    /// The time integrator: `VelocityVerlet` (default) or `SymplecticEuler`.
    #[serde(default)]
    pub integrator: Integrator,
    #[serde(default)]
    pub output: Output,
    pub materials: Vec<Material>,
    #[serde(default)]
    pub contact: ContactModel,
    #[serde(default)]
    pub particles: Vec<ParticleSource>,
    #[serde(default)]
    pub walls: Vec<Wall>,
    #[serde(default)]
    pub sinks: Vec<Sink>,
    /// The removed wall that is the gate, by name (`gate: "gate"`): the
    /// discharge figures (t50, t90, the kinetic energy at the gate, the
    /// flow-pattern tags) count from its removal. Left out, the earliest
    /// removed wall is the gate (the lab hopper's gate in a `hopper` scene).
    #[serde(default, with = "plain_some", skip_serializing_if = "Option::is_none")]
    pub gate: Option<String>,
    /// Particles (and pour regions) may start outside the walls or with no
    /// wall below them: a scene that means it says so (a projectile shot at
    /// a target, a cloud in free fall). Left out, the load refuses such a
    /// start (docs/SCENES.md, "Start checks").
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub outside_walls_allowed: bool,
    /// The lab slot hopper: expands into walls, a gate, a sink and a fill.
    #[serde(default)]
    pub hopper: Option<HopperSpec>,
    #[serde(default)]
    pub limits: Limits,
    /// Ends the run before `end_time` once nothing moves any more; `None`
    /// runs to `end_time` (or until every particle has left).
    #[serde(default = "default_end_when_still")]
    pub end_when_still: Option<Still>,
}

fn default_end_when_still() -> Option<Still> {
    Some(Still::default())
}

/// "Nothing moves any more": every particle slower than `speed` (spin counted
/// as |w| times the largest radius) for `duration`, after the last gate has gone.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Still {
    /// m/s; `None`: 1 % of sqrt(g d) of the smallest particle (2.8 mm/s for the
    /// lab hopper's 8 mm beads: such a bead moves a thirtieth of its diameter in
    /// `duration`), and never in a scene without gravity.
    #[serde(default)]
    pub speed: Option<f64>,
    /// s.
    #[serde(default = "default_still_duration")]
    pub duration: f64,
}

fn default_still_duration() -> f64 {
    0.1
}

impl Default for Still {
    fn default() -> Self {
        Self {
            speed: None,
            duration: default_still_duration(),
        }
    }
}

impl Scene {
    /// Parses scene text; `file` names it in messages.
    pub fn from_ron(text: &str, file: &str) -> Result<Scene, crate::error::SceneError> {
        ron::from_str(text).map_err(|e| {
            crate::error::SceneError::new(
                format!("line {}, column {}", e.position.line, e.position.col),
                format!("not a valid scene: {}", e.code),
                "compare with data/scenes/*.ron; every field is described in docs/SCENES.md",
            )
            .in_file(file)
        })
    }
}

/// An optional number written plainly (`1e-5`) rather than as RON's `Some(1e-5)`.
mod plain_option {
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Option<f64>, D::Error> {
        f64::deserialize(d).map(Some)
    }

    pub fn serialize<S: Serializer>(v: &Option<f64>, s: S) -> Result<S::Ok, S::Error> {
        match v {
            Some(x) => s.serialize_f64(*x),
            None => s.serialize_none(),
        }
    }
}

/// When results are written.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Output {
    /// Interval of the discharge curve and progress samples, s.
    #[serde(default = "default_interval")]
    pub interval: f64,
    /// Interval of particle trajectories (`--trace`), s; defaults to `interval`.
    #[serde(default)]
    pub trace_interval: Option<f64>,
    /// Interval of the ParaView (VTK) frames, s (`dem-validate run --vtk`
    /// overrides it); none when left out.
    #[serde(default)]
    pub vtk: Option<f64>,
    /// The force and torque each wall takes from the particles, written to
    /// `wall_loads.csv` (`dem-validate run --wall-loads` overrides the
    /// interval); none when left out, and the force pass then records nothing.
    #[serde(default)]
    pub wall_loads: Option<WallLoadOutput>,
    /// Coarse-grained fields (solid fraction, velocity, stress) on a grid,
    /// written as ParaView image data (`fields/`; `dem-validate run --fields`
    /// overrides the interval); none when left out, and the force pass then
    /// records no contact forces.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fields: Option<FieldOutput>,
}

/// What `output.fields` asks for: fields every `interval` s on a grid of
/// `cell` m, each the particles' quantities smoothed by a Gaussian of
/// standard deviation `width` m (cut off at 3 widths), as MercuryDPM's
/// coarse graining does (docs/OUTPUT.md, "Coarse-grained fields").
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FieldOutput {
    pub interval: f64,
    /// The grid's spacing, m; left out, the width.
    #[serde(default)]
    pub cell: Option<f64>,
    /// The kernel's width, m; left out, the mean particle diameter.
    #[serde(default)]
    pub width: Option<f64>,
    /// The box the grid covers; left out, the finite walls and every
    /// particle's start (give it where particles spread beyond both: a heap
    /// on an infinite floor).
    #[serde(default)]
    pub region: Option<Region>,
}

/// What `output.wall_loads` asks for.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct WallLoadOutput {
    /// Interval of the samples, s.
    pub interval: f64,
    /// Also each wall element's load (`element_loads.csv`: the elements in
    /// contact at each sample).
    #[serde(default)]
    pub elements: bool,
    /// Each sample is the mean load over this much simulated time before it,
    /// s (the trapezoid rule over the force evaluations, the impulse the
    /// walls took divided by the time): a settled bed's loads then add up to
    /// its weight although each step's ring (docs/OUTPUT.md). Left out, one
    /// contact time of the stiffest pair; `Some(0.0)`: the load at the
    /// sample's step alone.
    #[serde(default)]
    pub average: Option<f64>,
    /// The pressure on one wall by height (Janssen's profile):
    /// `wall_pressure.csv`.
    #[serde(default)]
    pub pressure: Option<PressureBands>,
}

/// `output.wall_loads.pressure`: a wall's contacts binned by the height (against
/// gravity) of the particle's centre into `bands` bands of equal height
/// over the wall's extent.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PressureBands {
    /// The wall's name in `walls`.
    pub wall: String,
    #[serde(default = "default_bands")]
    pub bands: usize,
}

fn default_bands() -> usize {
    20
}

fn default_interval() -> f64 {
    0.01
}

impl Default for Output {
    fn default() -> Self {
        Self {
            interval: default_interval(),
            trace_interval: None,
            vtk: None,
            wall_loads: None,
            fields: None,
        }
    }
}

/// The optional pieces of the contact model. Each costs nothing when off.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ContactModel {
    /// The normal force: `Linear` (the dashpot may pull at the end of a
    /// contact) or `ClampedLinear` (F_N >= 0, damping corrected to keep e).
    #[serde(default)]
    pub normal: NormalModel,
    #[serde(default)]
    pub tangential: TangentialModel,
    /// Turns on the materials' rolling resistance.
    #[serde(default)]
    pub rolling_resistance: bool,
    /// How contacts of polyhedra are found (spheres alone never use it).
    #[serde(default)]
    pub polyhedra: PolyhedronContact,
}

impl Default for ContactModel {
    fn default() -> Self {
        Self {
            normal: NormalModel::Linear,
            tangential: TangentialModel::StickSlip,
            rolling_resistance: false,
            polyhedra: PolyhedronContact::default(),
        }
    }
}

/// The two implementations of the polyhedron contact rule of docs/PHYSICS.md.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq, Eq)]
pub enum PolyhedronContact {
    /// The separating-axis test with clipping (the rule the GPU shader runs
    /// too): fast, for bulk runs.
    #[default]
    SeparatingAxis,
    /// parry3d's contact manifolds: the exact reference, several times slower.
    Exact,
}

/// Bounds that stop a run whose numerics have run away.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Limits {
    /// Largest overlap allowed, as a fraction of the smaller radius.
    #[serde(default = "default_max_overlap")]
    pub max_overlap: f64,
    /// Largest allowed rise of mechanical energy (kinetic + gravitational)
    /// above its starting value, as a fraction of the energy scale of the scene.
    #[serde(default = "default_energy_growth")]
    pub max_energy_growth: f64,
    /// The box particles must stay in; `None` takes the walls' finite
    /// elements, the sinks and the particles at the start, with a margin
    /// (`model::guards`).
    #[serde(default)]
    pub domain: Option<Region>,
    /// What a particle leaving the domain or moving faster than the scene's
    /// energy allows does: stop the run, or warn once per kind and go on.
    #[serde(default)]
    pub on_breach: OnBreach,
}

/// What a run-time guard does when it trips (a non-finite value always stops).
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq, Eq)]
pub enum OnBreach {
    #[default]
    Stop,
    Warn,
}

fn default_max_overlap() -> f64 {
    0.1
}
fn default_energy_growth() -> f64 {
    0.05
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            max_overlap: default_max_overlap(),
            max_energy_growth: default_energy_growth(),
            domain: None,
            on_breach: OnBreach::Stop,
        }
    }
}

/// A particle shape, as written in a scene.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub enum Shape {
    /// Radius in m.
    Sphere { radius: f64 },
    /// A regular convex solid (tetrahedron, cube, octahedron, dodecahedron,
    /// icosahedron), sized by circumscribed radius or volume-equivalent diameter.
    Platonic {
        solid: PlatonicSolid,
        size: PolyhedronSize,
    },
    /// The convex hull of these points, m. `convex: true` says every point is
    /// a corner, and is checked (a point inside the hull is then an error).
    Hull {
        vertices: Vec<Vec3>,
        #[serde(default)]
        convex: bool,
    },
    /// The convex hull of the vertices of an OBJ or STL file (a path relative
    /// to the scene file), multiplied by `scale` (file units to m).
    File {
        path: String,
        #[serde(default = "unit_scale")]
        scale: f64,
        #[serde(default)]
        convex: bool,
    },
}

fn unit_scale() -> f64 {
    1.0
}

/// How a platonic solid is sized, m.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub enum PolyhedronSize {
    /// Radius of the sphere through its corners.
    Circumradius(f64),
    /// Diameter of the sphere of the same volume.
    EquivalentDiameter(f64),
}

/// An axis-aligned box, m.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Region {
    pub min: Vec3,
    pub max: Vec3,
}

/// Where particles come from.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub enum ParticleSource {
    /// One particle, given explicitly.
    Particle {
        shape: Shape,
        material: String,
        position: Vec3,
        #[serde(default)]
        velocity: Vec3,
        #[serde(default)]
        angular_velocity: Vec3,
        /// Unit quaternion (w, x, y, z).
        #[serde(default = "identity_quaternion")]
        orientation: [f64; 4],
    },
    /// `count` particles on a jittered cubic lattice filling `region` from
    /// its bottom (lowest along gravity) up; sites that touch a wall are
    /// skipped. Settles into a loose random packing under gravity.
    Lattice {
        count: usize,
        /// One shape for every particle (or `sizes`, a distribution of them).
        #[serde(default, with = "plain_some", skip_serializing_if = "Option::is_none")]
        shape: Option<Shape>,
        #[serde(default, with = "plain_some", skip_serializing_if = "Option::is_none")]
        sizes: Option<Sizes>,
        material: String,
        region: Region,
        /// Gap between neighbouring particles as a fraction of the diameter.
        #[serde(default = "default_gap")]
        gap: f64,
        /// Random initial speed of each particle, m/s (breaks the lattice's symmetry).
        #[serde(default)]
        random_speed: f64,
        #[serde(default)]
        seed: u64,
    },
    /// `count` particles at random non-overlapping places in `region`
    /// (random sequential addition), as if poured.
    Random {
        count: usize,
        #[serde(default, with = "plain_some", skip_serializing_if = "Option::is_none")]
        shape: Option<Shape>,
        #[serde(default, with = "plain_some", skip_serializing_if = "Option::is_none")]
        sizes: Option<Sizes>,
        material: String,
        region: Region,
        #[serde(default)]
        seed: u64,
    },
    /// Particles poured in during the run: from `start` to `end`, at `rate`,
    /// in batches placed at random non-overlapping places in `region` (one
    /// batch every `interval`), each particle entering at `velocity`. A
    /// particle whose place is still taken when its batch is due waits for it
    /// to clear (docs/DESIGN.md, "Pouring"). Both backends.
    Pour {
        #[serde(default, with = "plain_some", skip_serializing_if = "Option::is_none")]
        shape: Option<Shape>,
        #[serde(default, with = "plain_some", skip_serializing_if = "Option::is_none")]
        sizes: Option<Sizes>,
        material: String,
        region: Region,
        rate: PourRate,
        /// s.
        #[serde(default)]
        start: f64,
        /// s; the last batch enters before this time.
        end: f64,
        /// m/s.
        #[serde(default)]
        velocity: Vec3,
        /// Time between batches, s; left out, the time a particle entering at
        /// `velocity` takes to fall through the region (so that a batch has
        /// left it before the next one comes).
        #[serde(
            default,
            deserialize_with = "plain_option::deserialize",
            serialize_with = "plain_option::serialize",
            skip_serializing_if = "Option::is_none"
        )]
        interval: Option<f64>,
        #[serde(default)]
        seed: u64,
    },
}

/// How much a `Pour` brings in.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
pub enum PourRate {
    /// kg/s over the window.
    MassRate(f64),
    /// This many particles over the window.
    Count(usize),
}

/// A size (or shape) distribution: each particle of a source is of one of
/// the classes, drawn from the source's seed with the classes' fractions.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Sizes {
    /// Whether the fractions count particles or their mass.
    #[serde(default)]
    pub fractions_by: FractionsBy,
    pub classes: Vec<SizeClass>,
}

/// What a size class's fraction is a fraction of.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq, Eq)]
pub enum FractionsBy {
    /// Of the particles.
    #[default]
    Number,
    /// Of the mass (turned into numbers by each class's particle mass).
    Mass,
}

/// One class of a distribution: a shape and its fraction (the fractions of
/// a distribution sum to 1).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SizeClass {
    pub shape: Shape,
    pub fraction: f64,
}

/// An optional value written plainly (`shape: Sphere(radius: 0.004)`)
/// rather than as RON's `Some(...)`.
mod plain_some {
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    pub fn deserialize<'de, D: Deserializer<'de>, T: Deserialize<'de>>(
        d: D,
    ) -> Result<Option<T>, D::Error> {
        T::deserialize(d).map(Some)
    }

    pub fn serialize<S: Serializer, T: Serialize>(v: &Option<T>, s: S) -> Result<S::Ok, S::Error> {
        match v {
            Some(x) => x.serialize(s),
            None => s.serialize_none(),
        }
    }
}

fn identity_quaternion() -> [f64; 4] {
    [1.0, 0.0, 0.0, 0.0]
}
fn default_gap() -> f64 {
    0.1
}

/// A wall: fixed, or moving as `motion` prescribes.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Wall {
    #[serde(default)]
    pub name: String,
    pub shape: WallShape,
    /// The wall is taken away at this time, s (a gate).
    #[serde(default)]
    pub removed_at: Option<f64>,
    /// A scene material the wall is made of: particles then meet it as they
    /// meet a particle of that material (docs/PHYSICS.md, "Wall materials").
    /// `None`: each particle's own `wall_friction` and `wall_stiffness`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub material: Option<String>,
    /// Prescribed motion from the wall's place at t = 0; `None`: fixed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub motion: Option<WallMotion>,
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub enum WallShape {
    /// An infinite plane; particles stay on the side `normal` points to.
    Plane { point: Vec3, normal: Vec3 },
    /// A convex planar polygon, vertices in order; touched from both sides.
    Polygon { vertices: Vec<Vec3> },
    /// A triangle mesh: vertices and triangles as index triples.
    Mesh {
        vertices: Vec<Vec3>,
        triangles: Vec<[u32; 3]>,
    },
    /// The triangles of an STL (binary or ASCII) or Wavefront OBJ file (a path
    /// relative to the scene file), placed as `rotation * (scale * p) +
    /// translation`: scaled (file units to m), then turned about the origin,
    /// then moved. Expands into one triangle element per face, as a `Mesh`.
    File {
        path: String,
        #[serde(default = "unit_scale")]
        scale: f64,
        /// m.
        #[serde(default)]
        translation: Vec3,
        /// Left out: none.
        #[serde(default)]
        rotation: Rotation,
    },
}

/// A rotation by `degrees` about `axis` (right-hand rule; the axis need not
/// be a unit vector). The default is none.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Rotation {
    pub axis: Vec3,
    pub degrees: f64,
}

impl Default for Rotation {
    fn default() -> Self {
        Self {
            axis: [0.0, 0.0, 1.0],
            degrees: 0.0,
        }
    }
}

/// A plane that removes and counts the particles whose centres pass behind it
/// (against `normal`).
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Sink {
    pub point: Vec3,
    pub normal: Vec3,
}

/// The lab slot hopper of the seed paper, built from a few numbers
/// (`hopper.rs` expands it into walls, a gate, a sink and a fill).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct HopperSpec {
    /// beta, degrees from the vertical, in (0, 90].
    pub half_angle_deg: f64,
    #[serde(default = "default_width")]
    pub width: f64,
    #[serde(default = "default_depth")]
    pub depth: f64,
    #[serde(default = "default_outlet")]
    pub outlet_width: f64,
    #[serde(default = "default_outlet_height")]
    pub outlet_height: f64,
    /// The gate is removed at this time, s: long enough for the fill to settle.
    pub gate_open_time: f64,
    /// How far below the outlet the sink removes particles, m.
    #[serde(default = "default_sink_below")]
    pub sink_below: f64,
    pub fill: HopperFill,
}

/// The particles dropped into the hopper before the gate opens.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct HopperFill {
    pub count: usize,
    #[serde(default, with = "plain_some", skip_serializing_if = "Option::is_none")]
    pub shape: Option<Shape>,
    #[serde(default, with = "plain_some", skip_serializing_if = "Option::is_none")]
    pub sizes: Option<Sizes>,
    pub material: String,
    #[serde(default)]
    pub seed: u64,
    /// Lattice gap as a fraction of the diameter.
    #[serde(default = "default_fill_gap")]
    pub gap: f64,
    /// Random initial speed, m/s, so that the fill settles into a random packing.
    #[serde(default = "default_fill_speed")]
    pub random_speed: f64,
    /// How the fill gets in: dropped from a lattice (the default), or poured
    /// down the centre as the seed paper fills (`gap` and `random_speed` then
    /// do nothing).
    #[serde(default)]
    pub method: FillMethod,
}

/// How the hopper's fill gets in.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq)]
pub enum FillMethod {
    /// A jittered lattice above the hopper, dropped at the start.
    #[default]
    Lattice,
    /// The `count` particles poured over `duration` (s) from a region
    /// `width` (m) wide across the centre, the whole depth through and
    /// `POUR_REGION_HEIGHT` tall, its bottom `drop_height` (m) above the top
    /// of the floors, each particle entering at `speed` (m/s) downwards.
    Pour {
        duration: f64,
        #[serde(default = "default_pour_width")]
        width: f64,
        #[serde(default = "default_drop_height")]
        drop_height: f64,
        #[serde(default = "default_pour_speed")]
        speed: f64,
    },
}

/// The height of the hopper's pour region, m.
pub const POUR_REGION_HEIGHT: f64 = 0.05;

fn default_pour_width() -> f64 {
    0.04
}
fn default_drop_height() -> f64 {
    0.25
}
fn default_pour_speed() -> f64 {
    1.0
}

fn default_width() -> f64 {
    0.14
}
fn default_depth() -> f64 {
    0.05
}
fn default_outlet() -> f64 {
    0.04
}
fn default_outlet_height() -> f64 {
    0.30
}
fn default_sink_below() -> f64 {
    0.03
}
fn default_fill_gap() -> f64 {
    0.2
}
fn default_fill_speed() -> f64 {
    0.1
}
