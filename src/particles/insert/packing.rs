//! Overlap queries of the insertion: the particles placed so far with a uniform grid hash
//! over their centres whose cell is the largest diameter, so that a query looks at 27 cells.

use crate::particles::InitialParticles;
use crate::vec3::{self, Vec3};
use std::collections::HashMap;

/// The largest of `values` (0 for none).
pub fn max_of(values: &[f64]) -> f64 {
    values.iter().copied().fold(0.0, f64::max)
}

/// Uniform grid hash over sphere centres. Valid while `cell` is at least the largest
/// diameter stored or queried: then overlapping spheres sit in neighbouring cells.
struct Grid {
    inverse_cell: f64,
    cells: HashMap<[i64; 3], Vec<u32>>,
}

impl Grid {
    fn new(cell: f64) -> Self {
        Grid {
            inverse_cell: 1.0 / cell,
            cells: HashMap::new(),
        }
    }

    fn cell_of(&self, p: Vec3) -> [i64; 3] {
        p.map(|x| (x * self.inverse_cell).floor() as i64)
    }

    fn insert(&mut self, p: Vec3, index: usize) {
        let index = u32::try_from(index).expect("fewer than 2^32 particles");
        self.cells.entry(self.cell_of(p)).or_default().push(index);
    }

    /// The first stored sphere that overlaps the sphere (`p`, `r`) by more than
    /// `tolerance` times the sum of the radii: its index and the overlap, m.
    fn first_overlap(
        &self,
        p: Vec3,
        r: f64,
        tolerance: f64,
        position: &[Vec3],
        radius: &[f64],
    ) -> Option<(usize, f64)> {
        let [cx, cy, cz] = self.cell_of(p);
        for dz in -1..=1 {
            for dy in -1..=1 {
                for dx in -1..=1 {
                    let Some(members) = self.cells.get(&[cx + dx, cy + dy, cz + dz]) else {
                        continue;
                    };
                    for &j in members {
                        let j = j as usize;
                        let reach = r + radius[j];
                        let overlap = reach - vec3::norm(vec3::sub(p, position[j]));
                        if overlap > tolerance * reach {
                            return Some((j, overlap));
                        }
                    }
                }
            }
        }
        None
    }
}

/// The particles inserted so far with a grid over them, sized for a new group.
pub struct Packing<'a> {
    pub out: &'a mut InitialParticles,
    grid: Grid,
}

impl<'a> Packing<'a> {
    /// A grid over `out` good for new spheres up to `largest_new` in diameter.
    pub fn new(out: &'a mut InitialParticles, largest_new: f64) -> Self {
        let cell = (2.0 * max_of(&out.radius)).max(largest_new);
        let mut grid = Grid::new(if cell > 0.0 { cell } else { 1.0 });
        for (i, &p) in out.position.iter().enumerate() {
            grid.insert(p, i);
        }
        Packing { out, grid }
    }

    pub fn overlap(&self, p: Vec3, r: f64, tolerance: f64) -> Option<(usize, f64)> {
        self.grid
            .first_overlap(p, r, tolerance, &self.out.position, &self.out.radius)
    }

    pub fn push(&mut self, p: Vec3, r: f64) {
        self.grid.insert(p, self.out.len());
        self.out.position.push(p);
        self.out.radius.push(r);
    }
}
