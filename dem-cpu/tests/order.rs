//! The particles are kept in space order (dem-cpu order.rs): re-sorted along
//! a Morton curve at each list rebuild. The order must stay invisible: the
//! state comes back in id order with each particle's own motion, and the
//! discharge log lists the particles of one step in id order.

mod common;
use common::*;
use dem_core::scene::Sink;
use dem_core::{Backend, Fields};

/// 125 spheres on a lattice 3 diameters apart, listed in an order far from
/// any space order (a stride through the lattice), each with its own velocity,
/// no gravity: free flight, x(t) = x0 + v t, and no contact ever.
/// A particle's start: position and velocity.
type Start = ([f64; 3], [f64; 3]);

fn scattered() -> (Setup, Vec<Start>) {
    let mut s = Setup::new(1e-5, material(0.5, 0.3));
    let mut start = Vec::new();
    for k in 0..125usize {
        let cell = (k * 48) % 125; // 48 is prime to 125: every cell once
        let (i, j, l) = (cell % 5, (cell / 5) % 5, cell / 25);
        let p = [i as f64 * 6.0 * R, j as f64 * 6.0 * R, l as f64 * 6.0 * R];
        let v = [0.01 * k as f64 / 125.0, -0.02, 0.005 * (k % 7) as f64];
        start.push((p, v));
        s.particles.push(sphere(p, v, [0.0; 3]));
    }
    (s, start)
}

#[test]
fn the_state_comes_back_in_id_order_with_each_particles_own_motion() {
    let (s, start) = scattered();
    let mut b = s.backend();
    // The skin is 0.1 d and the fastest sphere moves 0.022 m/s: the lists go
    // stale (and the particles are re-sorted) every few hundred steps.
    b.step(3000).unwrap();
    assert!(b.list_builds() > 2, "the run re-sorted the particles");
    let state = b.query(Fields::MOTION);
    let t = 3000.0 * 1e-5;
    for (k, &id) in state.ids.iter().enumerate() {
        assert_eq!(id as usize, k, "ids in ascending order");
        let (p0, v) = start[k];
        for c in 0..3 {
            // 3000 additions of v dt: a few hundred rounding errors of |x| at most.
            let exact = p0[c] + v[c] * t;
            assert!(
                (state.positions[k][c] - exact).abs() < 1e-13,
                "particle {k} axis {c}: {} against {exact}",
                state.positions[k][c]
            );
            assert_eq!(state.velocities[k][c], v[c]);
        }
    }
}

#[test]
fn one_steps_discharges_are_logged_in_id_order() {
    // A row of spheres listed right to left, all crossing the sink plane z = 0
    // in the same step; the space order puts them left to right.
    let mut s = Setup::new(1e-5, material(0.5, 0.3));
    for k in 0..20usize {
        let x = (19 - k) as f64 * 3.0 * R;
        s.particles
            .push(sphere([x, 0.0, 0.5e-5], [0.0, 0.0, -1.0], [0.0; 3]));
    }
    s.sinks.push(Sink {
        point: [0.0, 0.0, 0.0],
        normal: [0.0, 0.0, 1.0],
    });
    let mut b = s.backend();
    b.step(2).unwrap();
    let log = b.discharges();
    assert_eq!(log.len(), 20);
    assert!(log.iter().all(|d| d.time == log[0].time), "one step");
    let ids: Vec<u32> = log.iter().map(|d| d.id).collect();
    assert_eq!(ids, (0..20).collect::<Vec<u32>>());
}
