//! Size distributions and pours, as the model expands them: the drawn classes
//! follow their fractions (by number, or by mass), the time step rests on the
//! smallest size and the grid on the largest, and a pour's batches bring the
//! mass its rate says, clear of each other and of the walls.

use dem_core::model::Model;
use dem_core::scene::Scene;

const MATERIAL: &str = r#"materials: [Material(name: "bead", density: 2500.0, restitution: 0.5,
        friction: 0.3, wall_friction: 0.3, stiffness: Normal(1e5))]"#;

fn scene(particles: &str, extra: &str) -> String {
    format!(
        r#"Scene(name: "t", gravity: (0.0, 0.0, -9.81), end_time: 1.0, {MATERIAL},
    walls: [(shape: Plane(point: (0.0, 0.0, 0.0), normal: (0.0, 0.0, 1.0)))],
    particles: [{particles}], {extra})"#
    )
}

fn model(particles: &str) -> Model {
    Model::parse(&scene(particles, ""), "t.ron").unwrap_or_else(|e| panic!("{e}"))
}

fn error(particles: &str) -> String {
    Model::parse(&scene(particles, ""), "t.ron")
        .unwrap_err()
        .to_string()
}

const RADII: [f64; 3] = [0.002, 0.003, 0.004];

fn random(sizes: &str, count: usize) -> String {
    format!(
        r#"Random(count: {count}, sizes: {sizes}, material: "bead",
        region: Region(min: (0.0, 0.0, 0.01), max: (0.5, 0.5, 0.5)), seed: 4)"#
    )
}

/// Particles of each radius in `RADII`.
fn counts(m: &Model) -> [usize; 3] {
    let mut n = [0; 3];
    for p in m.all_particles() {
        let k = RADII
            .iter()
            .position(|&r| r == p.radius)
            .expect("a class radius");
        n[k] += 1;
    }
    n
}

/// Each count within 4 binomial standard deviations, sqrt(n p (1 - p)), of n p:
/// a draw outside it has a chance of 6e-5 (and the seed is fixed).
fn assert_binomial(n: [usize; 3], p: [f64; 3]) {
    let total: usize = n.iter().sum();
    for k in 0..3 {
        let mean = total as f64 * p[k];
        let sigma = (total as f64 * p[k] * (1.0 - p[k])).sqrt();
        assert!(
            (n[k] as f64 - mean).abs() < 4.0 * sigma,
            "class {k}: {} drawn, {mean:.1} +- {sigma:.1} expected",
            n[k]
        );
    }
}

const THREE: &str = r#"(classes: [(shape: Sphere(radius: 0.002), fraction: 0.5),
    (shape: Sphere(radius: 0.003), fraction: 0.3), (shape: Sphere(radius: 0.004), fraction: 0.2)])"#;

#[test]
fn number_fractions_are_drawn_as_given() {
    let m = model(&random(THREE, 3000));
    assert_eq!(m.particles.len(), 3000);
    assert_binomial(counts(&m), [0.5, 0.3, 0.2]);
    // Three shapes resolved, each once.
    assert_eq!(m.shapes.len(), 3);
}

#[test]
fn mass_fractions_become_number_fractions_by_particle_mass() {
    let sizes = THREE.replace("(classes", "(fractions_by: Mass, classes");
    let m = model(&random(&sizes, 3000));
    // n_k proportional to w_k / m_k, m_k proportional to r_k^3.
    let w = [0.5, 0.3, 0.2];
    let per: Vec<f64> = (0..3).map(|k| w[k] / RADII[k].powi(3)).collect();
    let sum: f64 = per.iter().sum();
    assert_binomial(counts(&m), [per[0] / sum, per[1] / sum, per[2] / sum]);
}

#[test]
fn one_shape_draws_nothing_and_keeps_its_places() {
    // A one-class distribution is the plain shape, to the bit.
    let one = r#"(classes: [(shape: Sphere(radius: 0.003), fraction: 1.0)])"#;
    let plain = random(one, 200).replace(&format!("sizes: {one}"), "shape: Sphere(radius: 0.003)");
    assert_eq!(model(&random(one, 200)).particles, model(&plain).particles);
}

#[test]
fn lattice_sites_are_spaced_for_the_largest_class() {
    let m = model(&format!(
        r#"Lattice(count: 500, sizes: {THREE}, material: "bead", gap: 0.1,
        region: Region(min: (0.0, 0.0, 0.0), max: (0.2, 0.2, 1.0)), seed: 2)"#
    ));
    assert_binomial(counts(&m), [0.5, 0.3, 0.2]);
    let ps = &m.particles;
    for i in 0..ps.len() {
        for j in i + 1..ps.len() {
            let gap = (ps[i].position - ps[j].position).norm() - ps[i].radius - ps[j].radius;
            assert!(gap > 0.0, "{i} and {j} overlap");
        }
    }
}

#[test]
fn the_step_takes_the_smallest_size_and_the_grid_the_largest() {
    let mixed = model(&random(THREE, 300));
    let smallest = model(&random(
        r#"(classes: [(shape: Sphere(radius: 0.002), fraction: 1.0)])"#,
        300,
    ));
    // The linear spring's contact time grows with the mass: the smallest pair is the shortest.
    assert_eq!(mixed.time_step, smallest.time_step);
    assert_eq!(mixed.max_radius(), 0.004);
}

#[test]
fn bad_fractions_are_refused_with_their_place() {
    let e = error(&random(&THREE.replace("0.2)", "0.1)"), 10));
    assert!(
        e.contains("particles[0].sizes.classes") && e.contains("sum to 0.9"),
        "{e}"
    );
    let e = error(&random(&THREE.replace("0.2)", "-0.2)"), 10));
    assert!(e.contains("particles[0].sizes.classes[2].fraction"), "{e}");
    let e = error(
        r#"Random(count: 10, material: "bead", region: Region(min: (0.0, 0.0, 0.01), max: (0.5, 0.5, 0.5)))"#,
    );
    assert!(e.contains("neither shape nor sizes"), "{e}");
    let e = error(&random(THREE, 10).replace("sizes:", "shape: Sphere(radius: 0.003), sizes:"));
    assert!(e.contains("both shape and sizes"), "{e}");
    let e = error(&random(&THREE.replace("0.004", "-0.004"), 10));
    assert!(
        e.contains("particles[0].sizes.classes[2].shape.radius"),
        "{e}"
    );
}

fn pour(rate: &str, extra: &str) -> String {
    format!(
        r#"Pour(sizes: {THREE}, material: "bead", rate: {rate}, start: 0.1, end: 0.5,
        region: Region(min: (-0.05, -0.05, 0.3), max: (0.05, 0.05, 0.35)), seed: 3{extra})"#
    )
}

#[test]
fn a_pour_brings_its_mass_rate_within_a_particle_per_batch() {
    let q = 0.2;
    let m = model(&pour(&format!("MassRate({q})"), ""));
    assert!(m.particles.is_empty(), "nothing is there at the start");
    assert!(m.pour.len() > 100);
    let m_max = m.pour.iter().map(|p| p.particle.mass).fold(0.0, f64::max);
    // Batches: the poured mass up to and with each batch against the rate over
    // the intervals begun by then; the batches' spacing is (end - start) / K.
    let mut times: Vec<f64> = m.pour.iter().map(|p| p.time).collect();
    times.dedup();
    let spacing = 0.4 / times.len() as f64;
    // The default interval is the fall time through the region, sqrt(2 h / g).
    assert!(spacing <= (2.0 * 0.05 / 9.81f64).sqrt() + 1e-12);
    for (k, t) in times.iter().enumerate() {
        assert!((t - (0.1 + k as f64 * spacing)).abs() < 1e-12);
        let poured: f64 = m
            .pour
            .iter()
            .filter(|p| p.time <= *t)
            .map(|p| p.particle.mass)
            .sum();
        let due = q * (k + 1) as f64 * spacing;
        assert!(
            poured >= due - 1e-12 && poured < due + m_max,
            "batch {k}: {poured} kg poured, {due} kg due"
        );
    }
    // Ids after the particles there at the start, in order of entry, steps ascending.
    for (j, p) in m.pour.iter().enumerate() {
        assert_eq!(p.particle.id as usize, j);
        assert_eq!(p.step, (p.time / m.time_step - 1e-9).ceil() as u64);
    }
    assert!(m.pour.windows(2).all(|w| w[0].step <= w[1].step));
    // The still rule waits for the last batch.
    assert!(m.end_when_still.unwrap().after >= m.last_pour_time().unwrap());
    assert_binomial(counts(&m), [0.5, 0.3, 0.2]);
}

#[test]
fn a_batch_is_clear_of_itself_and_of_the_walls_inside_its_region() {
    let m = model(&pour("Count(600)", ", interval: 0.05"));
    assert_eq!(m.pour.len(), 600, "a count is poured exactly");
    assert_eq!(
        m.pour
            .iter()
            .map(|p| p.time.to_bits())
            .collect::<std::collections::BTreeSet<_>>()
            .len(),
        8
    );
    for (i, a) in m.pour.iter().enumerate() {
        let (p, r) = (a.particle.position, a.particle.radius);
        assert!(p.x - r >= -0.05 && p.x + r <= 0.05 && p.z - r >= 0.3 && p.z + r <= 0.35);
        for b in &m.pour[i + 1..] {
            if b.time == a.time {
                let d = (b.particle.position - p).norm();
                assert!(d >= r + b.particle.radius, "{i} overlaps within its batch");
            }
        }
    }
}

#[test]
fn pour_mistakes_are_refused_with_their_place() {
    let e = error(&pour("MassRate(-1.0)", ""));
    assert!(e.contains("particles[0].rate"), "{e}");
    let e = error(&pour("MassRate(0.2)", "").replace("end: 0.5", "end: 0.05"));
    assert!(e.contains("particles[0].end"), "{e}");
    // Far more than random placement can put in the region at once.
    let e = error(&pour("MassRate(500.0)", ""));
    assert!(e.contains("particles[0].rate") && e.contains("jams"), "{e}");
    let e = Model::parse(
        &scene(
            &pour("MassRate(0.2)", ""),
            "limits: (domain: Some(Region(min: (-1.0, -1.0, -1.0), max: (1.0, 1.0, 0.34))))",
        ),
        "t.ron",
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("particles[0].region") && e.contains("limits.domain"),
        "{e}"
    );
}

#[test]
fn scenes_with_sizes_and_pours_write_back_as_they_read() {
    // The suite writes the scenes it runs as RON (dem-validate suite/cases.rs).
    let text = scene(
        &format!("{}, {}", random(THREE, 10), pour("Count(5)", "")),
        "",
    );
    let s = Scene::from_ron(&text, "t.ron").unwrap();
    let written = ron::ser::to_string_pretty(&s, Default::default()).unwrap();
    let back = Scene::from_ron(&written, "w.ron").unwrap();
    assert_eq!(format!("{back:?}"), format!("{s:?}"));
    assert!(
        written.contains("sizes:") && !written.contains("sizes: Some("),
        "{written}"
    );
}

#[test]
fn a_hopper_fill_poured_down_the_centre_loads_as_a_pour() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../data/scenes/hopper-60-spheres.ron"
    ))
    .unwrap()
    .replace(
        "random_speed: 0.1,",
        "random_speed: 0.1, method: Pour(duration: 1.0),",
    )
    .replace("gate_open_time: 0.6", "gate_open_time: 1.6");
    assert!(text.contains("method: Pour"));
    let m = Model::parse(&text, "hopper.ron").unwrap();
    assert!(m.particles.is_empty());
    assert_eq!(m.pour.len(), 2000);
    assert!(m.last_pour_time().unwrap() < 1.0);
    assert_eq!(m.gate_open_time(), Some(1.6));
    // Centred across the hopper's 14 cm, within the 4 cm band. (In 0.4 s the
    // batches would not fit: 2000 beads in 0.4 s at 1 m/s through 4 x 5 cm.)
    assert!(m
        .pour
        .iter()
        .all(|p| (p.particle.position.x - 0.07).abs() <= 0.02));
}
