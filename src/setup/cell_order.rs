//! The order in which a packed or generated sample is spawned: by cell of
//! a grid about two bounding radii wide, cells row by row, and within a
//! cell in input order. The hot systems index their packed buffers by
//! spawn order ([`crate::model::Particle::index`]), so particles that touch
//! sit close in memory: on the peers' packing tiled to 27k and 270k disks,
//! file order ran at 0.70 and 0.35 of the 2.7k rate per CPU second, cell
//! order at 0.84 and 0.45 (systems_docs/performance.md).
use glam::DVec2;

/// The input positions' indices in cell order (a permutation of
/// `0..pos.len()`). `cell` is the grid spacing (m); a degenerate spacing
/// or a sample spread over more than about four cells per particle falls
/// back to a coarser grid.
pub fn cell_order(pos: &[DVec2], cell: f64) -> Vec<usize> {
    let n = pos.len();
    if n == 0 {
        return Vec::new();
    }
    let (mut lo, mut hi) = (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY));
    for p in pos {
        lo = lo.min(*p);
        hi = hi.max(*p);
    }
    if !(lo.is_finite() && hi.is_finite()) {
        return (0..n).collect();
    }
    let span = hi - lo;
    let max_cells = (4 * n).max(1024) as f64;
    let cell = cell
        .max(1e-12)
        .max((span.x.max(1e-12) * span.y.max(1e-12) / max_cells).sqrt());
    let nx = ((span.x / cell).floor().clamp(0.0, 1e6) as usize) + 1;
    let key = |p: DVec2| -> usize {
        let ix = (((p.x - lo.x) / cell) as usize).min(nx - 1);
        let iy = ((p.y - lo.y) / cell) as usize;
        iy * nx + ix
    };
    let mut order: Vec<usize> = (0..n).collect();
    // Stable: within a cell, input order.
    order.sort_by_key(|&i| key(pos[i]));
    order
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_of_cells_then_input_order() {
        // Three cells of width 1 in a row at y = 0, one cell above.
        let pos = [
            DVec2::new(2.5, 0.5), // cell (2, 0)
            DVec2::new(0.5, 1.5), // cell (0, 1)
            DVec2::new(0.0, 0.0), // cell (0, 0); the grid starts here
            DVec2::new(2.1, 0.9), // cell (2, 0), after 0
            DVec2::new(1.5, 0.5), // cell (1, 0)
        ];
        assert_eq!(cell_order(&pos, 1.0), vec![2, 4, 0, 3, 1]);
    }

    #[test]
    fn a_permutation_even_for_odd_input() {
        let pos = [DVec2::ZERO; 7];
        assert_eq!(cell_order(&pos, 0.0), (0..7).collect::<Vec<_>>());
        let pos = [DVec2::new(f64::NAN, 0.0), DVec2::ONE];
        assert_eq!(cell_order(&pos, 1.0), vec![0, 1]);
        let mut spread: Vec<DVec2> = (0..100)
            .map(|i| DVec2::new((i * 37 % 100) as f64 * 1e3, (i * 11 % 100) as f64))
            .collect();
        spread.push(DVec2::splat(1e9));
        let mut o = cell_order(&spread, 1e-3);
        o.sort();
        assert_eq!(o, (0..101).collect::<Vec<_>>());
    }
}
