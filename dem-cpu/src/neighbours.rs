//! Broad phase: a uniform grid (counting sort into cells of the largest
//! interaction range) builds a Verlet list of the particles and wall
//! elements within reach plus a skin. The list is rebuilt only when some
//! particle has moved more than half the skin since the last build, or when
//! particles were removed (docs/DESIGN.md, "Broad phase", has the measurement
//! that chose the skin).

use crate::particles::Particle;
use crate::walls::Walls;
use crate::CpuBackend;
use dem_core::position::Position;
use dem_core::real::Real;
use nalgebra::Vector3;
use rayon::prelude::*;

/// Compressed rows: the neighbours of particle i are `items[start[i]..start[i + 1]]`.
#[derive(Clone, Debug, Default)]
pub struct Rows {
    pub start: Vec<u32>,
    pub items: Vec<u32>,
}

impl Rows {
    #[inline(always)]
    pub fn of(&self, i: usize) -> &[u32] {
        &self.items[self.start[i] as usize..self.start[i + 1] as usize]
    }

    /// Builds rows in parallel: `count(i)` then `fill(i, out)`, which must
    /// write exactly `count(i)` items. The result does not depend on the
    /// number of threads.
    fn build(
        n: usize,
        count: impl Fn(usize) -> usize + Sync,
        fill: impl Fn(usize, &mut [u32]) + Sync,
    ) -> Rows {
        let counts: Vec<u32> = (0..n).into_par_iter().map(|i| count(i) as u32).collect();
        let mut start = Vec::with_capacity(n + 1);
        let mut total = 0u32;
        start.push(0);
        for c in &counts {
            total += c;
            start.push(total);
        }
        let mut items = vec![0u32; total as usize];
        let mut slices: Vec<&mut [u32]> = Vec::with_capacity(n);
        let mut rest = items.as_mut_slice();
        for c in &counts {
            let (head, tail) = rest.split_at_mut(*c as usize);
            slices.push(head);
            rest = tail;
        }
        slices
            .into_par_iter()
            .enumerate()
            .for_each(|(i, out)| fill(i, out));
        Rows { start, items }
    }
}

/// The Verlet lists and what is needed to know when to rebuild them.
#[derive(Clone, Debug)]
pub struct NeighbourList<R: Real> {
    pub skin: R,
    pub particles: Rows,
    pub walls: Rows,
    /// Positions at the last build.
    pub anchor: Vec<Vector3<R>>,
    /// The simulated time of the last build (which walls were in place).
    pub built_time: f64,
    pub builds: u64,
    /// How far from each rotating wall's axis the particles reach at the last
    /// build, m (moving_walls.rs); empty without moving walls.
    pub wall_reach: Vec<f64>,
}

impl<R: Real> NeighbourList<R> {
    pub fn new(skin: R) -> Self {
        Self {
            skin,
            particles: Rows::default(),
            walls: Rows::default(),
            anchor: Vec::new(),
            built_time: 0.0,
            builds: 0,
            wall_reach: Vec::new(),
        }
    }

    /// The positions at the last build, and the squared distance from them
    /// beyond which a pair now within reach may be missing from the list (half
    /// the skin): the integrate stage's drift checks each particle against it.
    pub fn anchors(&self) -> (&[Vector3<R>], R) {
        let limit = self.skin * R::of(0.5);
        (&self.anchor, limit * limit)
    }

    /// Lists for the particles and the walls in place at `time`.
    pub fn rebuild(&mut self, particles: &[Particle<R>], walls: &Walls<R>, time: f64) {
        let n = particles.len();
        self.builds += 1;
        self.built_time = time;
        self.anchor = particles.iter().map(|p| p.pos.approx()).collect();
        self.wall_reach = if walls.moving() {
            // A particle drifts up to half the skin before the lists go stale.
            walls.reach_of(&self.anchor, self.skin.to_f64())
        } else {
            Vec::new()
        };
        if n == 0 {
            self.particles = Rows {
                start: vec![0],
                items: vec![],
            };
            self.walls = Rows {
                start: vec![0],
                items: vec![],
            };
            return;
        }
        let skin = self.skin;
        // The old lists go before the new are built: a large run never holds both.
        self.particles = Rows::default();
        self.walls = Rows::default();
        let grid = Grid::new(particles, skin);
        self.particles = Rows::build(
            n,
            |i| grid.neighbours(particles, i, skin, |_| {}),
            |i, out| {
                let mut k = 0;
                grid.neighbours(particles, i, skin, |j| {
                    out[k] = j;
                    k += 1;
                });
            },
        );
        // Walls of many elements through the grid, the others scanned as they
        // always were (the same elements in the same order either way).
        let reach = |i: usize| particles[i].radius + skin;
        self.walls = if walls.gridded(|| (particles_max_radius(particles) + skin).to_f64()) {
            Rows::build(
                n,
                |i| {
                    walls
                        .near_gridded(&particles[i].pos.approx(), reach(i), time)
                        .count()
                },
                |i, out| {
                    for (slot, e) in out.iter_mut().zip(walls.near_gridded(
                        &particles[i].pos.approx(),
                        reach(i),
                        time,
                    )) {
                        *slot = e;
                    }
                },
            )
        } else {
            Rows::build(
                n,
                |i| {
                    walls
                        .near(&particles[i].pos.approx(), particles[i].radius + skin, time)
                        .count()
                },
                |i, out| {
                    for (slot, e) in out.iter_mut().zip(walls.near(
                        &particles[i].pos.approx(),
                        particles[i].radius + skin,
                        time,
                    )) {
                        *slot = e;
                    }
                },
            )
        };
    }

    /// Bytes held by the lists (for the memory report).
    pub fn bytes(&self) -> usize {
        4 * (self.particles.start.len()
            + self.particles.items.len()
            + self.walls.start.len()
            + self.walls.items.len())
            + std::mem::size_of::<Vector3<R>>() * self.anchor.len()
    }
}

/// A dense grid over the particles' bounding box; particles sorted by cell.
struct Grid<R: Real> {
    origin: Vector3<R>,
    inv_cell: R,
    dims: [usize; 3],
    /// Particle indices sorted by cell; cell c holds `sorted[cell_start[c]..cell_start[c+1]]`.
    sorted: Vec<u32>,
    cell_start: Vec<u32>,
}

impl<R: Real> Grid<R> {
    fn new(particles: &[Particle<R>], skin: R) -> Self {
        let mut lo = particles[0].pos.approx();
        let mut hi = lo;
        let mut rmax = R::zero();
        for p in particles {
            lo = lo.inf(&p.pos.approx());
            hi = hi.sup(&p.pos.approx());
            rmax = rmax.max(p.radius);
        }
        // Cells no smaller than the longest reach, and no more cells than a few per particle
        // (a stray particle far away must not make the grid huge).
        // Padded a little: cell indices come from separately rounded positions, and a
        // pair at exactly the longest reach must still land in adjacent cells.
        let mut cell = (R::of(2.0) * rmax + skin) * R::of(1.0 + 1e-6);
        let extent = hi - lo;
        let max_cells = (4 * particles.len()).max(64) as f64;
        loop {
            let cells: f64 = (0..3)
                .map(|k| (extent[k] / cell).to_f64().floor() + 1.0)
                .product();
            if cells <= max_cells {
                break;
            }
            cell *= R::of(1.5);
        }
        let dims = [0, 1, 2].map(|k| (extent[k] / cell).to_f64().floor() as usize + 1);
        let inv_cell = R::one() / cell;
        let cell_of = |p: &Vector3<R>| -> usize {
            let c = [0, 1, 2]
                .map(|k| (((p[k] - lo[k]) * inv_cell).to_f64().floor() as usize).min(dims[k] - 1));
            (c[2] * dims[1] + c[1]) * dims[0] + c[0]
        };
        let total = dims[0] * dims[1] * dims[2];
        let cells: Vec<u32> = particles
            .par_iter()
            .map(|p| cell_of(&p.pos.approx()) as u32)
            .collect();
        let mut cell_start = vec![0u32; total + 1];
        for &c in &cells {
            cell_start[c as usize + 1] += 1;
        }
        for c in 0..total {
            cell_start[c + 1] += cell_start[c];
        }
        let mut fill = cell_start.clone();
        let mut sorted = vec![0u32; particles.len()];
        for (i, &c) in cells.iter().enumerate() {
            sorted[fill[c as usize] as usize] = i as u32;
            fill[c as usize] += 1;
        }
        Grid {
            origin: lo,
            inv_cell,
            dims,
            sorted,
            cell_start,
        }
    }

    /// Calls `found(j)` for every particle j != i within reach + skin of i,
    /// in a fixed order; returns how many.
    fn neighbours(
        &self,
        particles: &[Particle<R>],
        i: usize,
        skin: R,
        mut found: impl FnMut(u32),
    ) -> usize {
        let p = &particles[i];
        let x = p.pos.approx();
        let c = [0, 1, 2].map(|k| {
            (((x[k] - self.origin[k]) * self.inv_cell).to_f64().floor() as i64)
                .clamp(0, self.dims[k] as i64 - 1)
        });
        let mut n = 0;
        for z in (c[2] - 1).max(0)..=(c[2] + 1).min(self.dims[2] as i64 - 1) {
            for y in (c[1] - 1).max(0)..=(c[1] + 1).min(self.dims[1] as i64 - 1) {
                let row = (z as usize * self.dims[1] + y as usize) * self.dims[0];
                let x0 = (c[0] - 1).max(0) as usize;
                let x1 = (c[0] + 1).min(self.dims[0] as i64 - 1) as usize;
                // Cells x0..=x1 of one row are contiguous in the sorted array.
                let from = self.cell_start[row + x0] as usize;
                let to = self.cell_start[row + x1 + 1] as usize;
                for &j in &self.sorted[from..to] {
                    if j as usize == i {
                        continue;
                    }
                    let q = &particles[j as usize];
                    let reach = p.radius + q.radius + skin;
                    // From the rounded positions, as a resumed run rebuilds them (saved.rs).
                    if (p.pos.approx() - q.pos.approx()).norm_squared() < reach * reach {
                        found(j);
                        n += 1;
                    }
                }
            }
        }
        n
    }
}

impl<R: Real> CpuBackend<R> {
    /// Re-sorts the particles along space, then builds the lists (and the
    /// pair-once slots) for the new order.
    pub(crate) fn rebuild_lists(&mut self) {
        let time = self.time();
        self.walls.place(time);
        let rmax = self
            .particles
            .iter()
            .fold(R::zero(), |r, p| r.max(p.radius));
        let cell = R::of(2.0) * rmax + self.lists.skin;
        self.pool.install(|| {
            crate::order::sort_by_space(&mut self.particles, self.springs.as_mut(), cell);
            self.lists.rebuild(&self.particles, &self.walls, time)
        });
        if let Some(pairs) = &mut self.pairs {
            pairs.rebuild(&self.particles, &self.lists);
        }
    }
}

/// The largest radius of `particles` (the reach of the widest wall search).
fn particles_max_radius<R: Real>(particles: &[Particle<R>]) -> R {
    particles
        .iter()
        .map(|p| p.radius)
        .fold(R::zero(), |a, b| a.max(b))
}
