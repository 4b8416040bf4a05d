//! The staggered (MAC) layout: velocity component `d` lives on the faces normal to axis `d`.
//! This module builds, once, what each face is (interior unknown, fixed value, pressure
//! outlet), its two cells and its six momentum neighbours, from the grid, the boundaries and
//! the solid cells. Face (i, j, k) of component d is the low face of cell (i, j, k); a
//! non-periodic axis has one more face than cells along it.

use crate::fluid::boundary::Boundary;
use crate::grid::Grid;

/// No neighbour: zero shear (slip wall), zero gradient (outlet), or a single cell along a
/// periodic axis.
pub(crate) const NONE: u32 = u32::MAX;
/// A no-slip wall half a spacing away (a domain wall or the face of a solid cell).
pub(crate) const WALL: u32 = u32::MAX - 1;
/// A velocity inlet half a spacing away: its tangential velocity is the wall value.
pub(crate) const INLET: u32 = u32::MAX - 2;

/// What a face's velocity is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum FaceKind {
    /// Prescribed: a wall, an inlet, or a face of a solid cell.
    Fixed,
    /// Unknown, between two fluid cells.
    Interior,
    /// Unknown, on a pressure outlet at the low end of the axis (only the high cell exists).
    OutletLow,
    /// Unknown, on a pressure outlet at the high end of the axis (only the low cell exists).
    OutletHigh,
}

/// The faces of one velocity component.
#[derive(Debug, Clone)]
pub(crate) struct FaceSet {
    /// The axis the faces are normal to (the velocity component they carry).
    pub axis: usize,
    /// Faces per axis.
    pub dims: [usize; 3],
    /// The grid's periodic axes (the face grid wraps along them).
    pub periodic: [bool; 3],
    pub kind: Vec<FaceKind>,
    /// The cell on the low side and on the high side (NONE outside the grid).
    pub cells: Vec<[u32; 2]>,
    /// Momentum neighbours, slot 2 a + s for axis a, side s (0: -, 1: +): a face index, or
    /// NONE / WALL / INLET.
    pub neighbours: Vec<[u32; 6]>,
    /// For the tangential slots (a != axis): the faces of component a that carry the mass
    /// flux through that side of this face's control volume, one per adjacent cell
    /// (NONE where the cell does not exist).
    pub flux_faces: Vec<[[u32; 2]; 6]>,
}

impl FaceSet {
    pub fn len(&self) -> usize {
        self.kind.len()
    }

    #[inline(always)]
    pub fn index(&self, ijk: [usize; 3]) -> usize {
        ijk[0] + self.dims[0] * (ijk[1] + self.dims[1] * ijk[2])
    }

    /// The low face (side 0) or high face (side 1) of cell `ijk`.
    #[inline(always)]
    pub fn of_cell(&self, ijk: [usize; 3], side: usize) -> usize {
        let mut f = ijk;
        if side == 1 {
            f[self.axis] += 1;
            if f[self.axis] == self.dims[self.axis] {
                f[self.axis] = 0; // periodic: the high face of the last cell is face 0
            }
        }
        self.index(f)
    }
}

/// Builds the three face sets.
pub(crate) fn build(grid: &Grid, boundaries: &[[Boundary; 2]; 3], solid: &[bool]) -> [FaceSet; 3] {
    let dims_of = |d: usize| {
        let mut dims = grid.cells;
        if !grid.periodic[d] {
            dims[d] += 1;
        }
        dims
    };
    let all_dims = [dims_of(0), dims_of(1), dims_of(2)];
    let mut sets: Vec<FaceSet> = (0..3)
        .map(|d| build_kinds(grid, boundaries, solid, d, all_dims[d]))
        .collect();
    for d in 0..3 {
        let (neighbours, flux_faces) = build_neighbours(grid, boundaries, &sets, d, &all_dims);
        sets[d].neighbours = neighbours;
        sets[d].flux_faces = flux_faces;
    }
    let mut it = sets.into_iter();
    [it.next().unwrap(), it.next().unwrap(), it.next().unwrap()]
}

fn build_kinds(
    grid: &Grid,
    boundaries: &[[Boundary; 2]; 3],
    solid: &[bool],
    d: usize,
    dims: [usize; 3],
) -> FaceSet {
    let n = grid.cells[d];
    let count = dims[0] * dims[1] * dims[2];
    let mut kind = Vec::with_capacity(count);
    let mut cells = Vec::with_capacity(count);
    for k in 0..dims[2] {
        for j in 0..dims[1] {
            for i in 0..dims[0] {
                let ijk = [i, j, k];
                let lo = if ijk[d] > 0 {
                    let mut c = ijk;
                    c[d] -= 1;
                    Some(grid.index(c[0], c[1], c[2]))
                } else if grid.periodic[d] {
                    let mut c = ijk;
                    c[d] = n - 1;
                    Some(grid.index(c[0], c[1], c[2]))
                } else {
                    None
                };
                let hi = (ijk[d] < n).then(|| grid.index(i, j, k));
                let is_solid = |c: usize| solid.get(c).copied().unwrap_or(false);
                let outlet =
                    |side: usize| matches!(boundaries[d][side], Boundary::PressureOutlet(_));
                let kd = match (lo, hi) {
                    (Some(l), Some(h)) => {
                        if is_solid(l) || is_solid(h) {
                            FaceKind::Fixed
                        } else {
                            FaceKind::Interior
                        }
                    }
                    (None, Some(h)) if outlet(0) && !is_solid(h) => FaceKind::OutletLow,
                    (Some(l), None) if outlet(1) && !is_solid(l) => FaceKind::OutletHigh,
                    _ => FaceKind::Fixed,
                };
                kind.push(kd);
                cells.push([lo.map_or(NONE, |c| c as u32), hi.map_or(NONE, |c| c as u32)]);
            }
        }
    }
    FaceSet {
        axis: d,
        dims,
        periodic: grid.periodic,
        kind,
        cells,
        neighbours: Vec::new(),
        flux_faces: Vec::new(),
    }
}

type Neighbours = (Vec<[u32; 6]>, Vec<[[u32; 2]; 6]>);

fn build_neighbours(
    grid: &Grid,
    boundaries: &[[Boundary; 2]; 3],
    sets: &[FaceSet],
    d: usize,
    all_dims: &[[usize; 3]; 3],
) -> Neighbours {
    let fs = &sets[d];
    let dims = fs.dims;
    let mut neighbours = vec![[NONE; 6]; fs.len()];
    let mut flux_faces = vec![[[NONE; 2]; 6]; fs.len()];
    for k in 0..dims[2] {
        for j in 0..dims[1] {
            for i in 0..dims[0] {
                let ijk = [i, j, k];
                let f = fs.index(ijk);
                if fs.kind[f] == FaceKind::Fixed {
                    continue;
                }
                for a in 0..3 {
                    for s in 0..2 {
                        let slot = 2 * a + s;
                        // The neighbouring face along a on side s, if inside the face grid.
                        let na = dims[a];
                        let periodic = grid.periodic[a];
                        let nb_pos = if s == 0 {
                            if ijk[a] > 0 {
                                Some(ijk[a] - 1)
                            } else if periodic && na > 1 {
                                Some(na - 1)
                            } else {
                                None
                            }
                        } else if ijk[a] + 1 < na {
                            Some(ijk[a] + 1)
                        } else if periodic && na > 1 {
                            Some(0)
                        } else {
                            None
                        };
                        let code = match nb_pos {
                            Some(p) => {
                                let mut g = ijk;
                                g[a] = p;
                                let g = fs.index(g);
                                if a != d && fs.kind[g] == FaceKind::Fixed {
                                    // Same position along d: fixed only as a solid cell's face.
                                    WALL
                                } else {
                                    g as u32
                                }
                            }
                            // Along d the face grid ends only beyond an outlet face.
                            None if a == d => NONE,
                            None => match boundaries[a][s] {
                                Boundary::NoSlip => WALL,
                                Boundary::VelocityInlet { .. } => INLET,
                                Boundary::Slip
                                | Boundary::PressureOutlet(_)
                                | Boundary::Periodic => NONE,
                            },
                        };
                        neighbours[f][slot] = code;
                        if a != d {
                            // Mass flux through this side: the a-faces of the adjacent cells.
                            let fa = &sets[a];
                            debug_assert_eq!(fa.dims, all_dims[a]);
                            for (n, &c) in fs.cells[f].iter().enumerate() {
                                if c != NONE {
                                    let cijk = grid.ijk(c as usize);
                                    flux_faces[f][slot][n] = fa.of_cell(cijk, s) as u32;
                                }
                            }
                        }
                    }
                }
            }
        }
    }
    (neighbours, flux_faces)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn walls() -> [[Boundary; 2]; 3] {
        std::array::from_fn(|_| [Boundary::NoSlip, Boundary::NoSlip])
    }

    #[test]
    fn counts_kinds_and_neighbours() {
        let mut b = walls();
        b[0] = [Boundary::Periodic, Boundary::Periodic];
        b[2] = [
            Boundary::inlet([0.0, 0.0, 1.0]),
            Boundary::PressureOutlet(0.0),
        ];
        let grid = Grid::new([0.0; 3], [1.0; 3], [4, 3, 5], [true, false, false]);
        let solid = vec![false; grid.len()];
        let fs = build(&grid, &b, &solid);
        assert_eq!(fs[0].dims, [4, 3, 5]);
        assert_eq!(fs[1].dims, [4, 4, 5]);
        assert_eq!(fs[2].dims, [4, 3, 6]);
        // x faces: all interior (periodic). y faces: walls at j = 0 and 3.
        assert!(fs[0].kind.iter().all(|k| *k == FaceKind::Interior));
        let fy = &fs[1];
        assert_eq!(fy.kind[fy.index([1, 0, 2])], FaceKind::Fixed);
        assert_eq!(fy.kind[fy.index([1, 3, 2])], FaceKind::Fixed);
        assert_eq!(fy.kind[fy.index([1, 1, 2])], FaceKind::Interior);
        // z faces: inlet fixed at k = 0, outlet unknown at k = 5.
        let fz = &fs[2];
        assert_eq!(fz.kind[fz.index([0, 0, 0])], FaceKind::Fixed);
        assert_eq!(fz.kind[fz.index([0, 0, 5])], FaceKind::OutletHigh);
        // Periodic wrap of the x faces.
        let fx = &fs[0];
        let f = fx.index([0, 1, 2]);
        assert_eq!(fx.neighbours[f][0], fx.index([3, 1, 2]) as u32);
        // Tangential neighbours of an x face next to the y walls and the z inlet/outlet.
        let f = fx.index([2, 0, 0]);
        assert_eq!(fx.neighbours[f][2], WALL);
        assert_eq!(fx.neighbours[f][4], INLET);
        let f = fx.index([2, 0, 4]);
        assert_eq!(fx.neighbours[f][5], NONE);
        // The outlet face has no neighbour beyond it along z.
        let f = fz.index([1, 1, 5]);
        assert_eq!(fz.neighbours[f][5], NONE);
        assert_eq!(fz.neighbours[f][4], fz.index([1, 1, 4]) as u32);
    }

    #[test]
    fn solid_cells_fix_their_faces_and_act_as_walls() {
        let grid = Grid::new([0.0; 3], [1.0; 3], [3, 3, 1], [false; 3]);
        let mut solid = vec![false; grid.len()];
        solid[grid.index(1, 1, 0)] = true;
        let b = walls();
        let fs = build(&grid, &b, &solid);
        let fx = &fs[0];
        assert_eq!(fx.kind[fx.index([1, 1, 0])], FaceKind::Fixed);
        assert_eq!(fx.kind[fx.index([2, 1, 0])], FaceKind::Fixed);
        // The x face below the solid cell sees a wall above it.
        let f = fx.index([1, 0, 0]);
        assert_eq!(fx.kind[f], FaceKind::Interior);
        assert_eq!(fx.neighbours[f][3], WALL);
    }
}
