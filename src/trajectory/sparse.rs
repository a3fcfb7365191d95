//! A sparse matrix with a fixed pattern whose values are refilled every iteration.
//!
//! Clarabel's `update_A`/`update_P` keep the factorization's symbolic analysis only if the
//! pattern never changes, so entries are registered once as slots (explicit zeros kept);
//! each iteration writes slot values and scatters them into the CSC value array. Several
//! slots may land on the same matrix entry; their values add.

use clarabel::algebra::CscMatrix;

/// Fixed-pattern sparse matrix builder.
#[derive(Debug, Clone, Default)]
pub struct Pattern {
    rows: Vec<usize>,
    cols: Vec<usize>,
}

/// A handle to one registered entry.
pub type Slot = usize;

impl Pattern {
    /// Register entry (row, col); returns its slot.
    pub fn add(&mut self, row: usize, col: usize) -> Slot {
        self.rows.push(row);
        self.cols.push(col);
        self.rows.len() - 1
    }

    /// Number of slots.
    pub fn len(&self) -> usize {
        self.rows.len()
    }

    /// True when no slot is registered.
    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }

    /// Compress into an `m × n` CSC matrix (zeros) and the slot → value-index map.
    pub fn compress(&self, m: usize, n: usize) -> (CscMatrix<f64>, Vec<usize>) {
        let order = self.column_major_order(n);
        let mut colptr = vec![0usize; n + 1];
        let mut rowval = Vec::with_capacity(order.len());
        let mut map = vec![0usize; order.len()];
        let mut last: Option<(usize, usize)> = None;
        for &k in &order {
            let (r, c) = (self.rows[k], self.cols[k]);
            assert!(r < m && c < n, "entry ({r}, {c}) outside {m} × {n}");
            if last != Some((r, c)) {
                rowval.push(r);
                colptr[c + 1] += 1;
                last = Some((r, c));
            }
            map[k] = rowval.len() - 1;
        }
        for c in 0..n {
            colptr[c + 1] += colptr[c];
        }
        let nnz = rowval.len();
        (CscMatrix::new(m, n, colptr, rowval, vec![0.0; nnz]), map)
    }

    /// The slots in column-major order (by column, then by row): bucketed by column, each
    /// column's few slots then sorted by row. A comparison sort of all the slots by the pair
    /// took three times the instructions on a replan's subproblem patterns (callgrind, 1.5e7
    /// against 4.7e6 for the four of a replan).
    fn column_major_order(&self, n: usize) -> Vec<usize> {
        let mut start = vec![0usize; n + 1];
        for &c in &self.cols {
            if c < n {
                start[c + 1] += 1;
            }
        }
        for c in 0..n {
            start[c + 1] += start[c];
        }
        // A slot outside the n columns goes last, for `compress` to refuse.
        let mut order = vec![usize::MAX; self.cols.len()];
        let mut next = start.clone();
        let mut outside = start[n];
        for (k, &c) in self.cols.iter().enumerate() {
            let at = if c < n { &mut next[c] } else { &mut outside };
            order[*at] = k;
            *at += 1;
        }
        for c in 0..n {
            order[start[c]..start[c + 1]].sort_unstable_by_key(|&k| self.rows[k]);
        }
        order
    }
}

/// Slot values and their scatter into a CSC value array.
#[derive(Debug, Clone)]
pub struct Values {
    /// One value per slot.
    pub slot: Vec<f64>,
    map: Vec<usize>,
    /// The CSC value array (length nnz).
    pub nz: Vec<f64>,
}

impl Values {
    /// Values for a compressed pattern.
    pub fn new(map: Vec<usize>, nnz: usize) -> Self {
        Self {
            slot: vec![0.0; map.len()],
            map,
            nz: vec![0.0; nnz],
        }
    }

    /// Sum slot values into `nz`.
    pub fn scatter(&mut self) {
        self.nz.iter_mut().for_each(|v| *v = 0.0);
        for (k, &i) in self.map.iter().enumerate() {
            self.nz[i] += self.slot[k];
        }
    }
}

/// out += P x for a symmetric P given by its upper triangle (`colptr`, `rowval`, `values` in
/// compressed columns; entries below the diagonal, if any, are ignored).
pub fn symmetric_upper_mul_add(
    colptr: &[usize],
    rowval: &[usize],
    values: &[f64],
    x: &[f64],
    out: &mut [f64],
) {
    for c in 0..x.len() {
        for k in colptr[c]..colptr[c + 1] {
            let r = rowval[k];
            if r > c {
                continue;
            }
            out[r] += values[k] * x[c];
            if r != c {
                out[c] += values[k] * x[r];
            }
        }
    }
}

/// out −= A x for A in compressed columns (`colptr`, `rowval`, `values`); columns whose x is
/// zero are skipped.
pub fn csc_mul_sub(colptr: &[usize], rowval: &[usize], values: &[f64], x: &[f64], out: &mut [f64]) {
    for (c, &xc) in x.iter().enumerate() {
        if xc != 0.0 {
            for k in colptr[c]..colptr[c + 1] {
                out[rowval[k]] -= values[k] * xc;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// b − A x against the dense product, A = [1 0 2; 0 3 0] (the middle column's x zero).
    #[test]
    fn a_compressed_column_product_is_the_dense_one() {
        let (colptr, rowval, values) = (vec![0, 1, 2, 3], vec![0, 1, 0], vec![1.0, 3.0, 2.0]);
        let mut out = vec![10.0, 20.0];
        csc_mul_sub(&colptr, &rowval, &values, &[1.0, 0.0, 4.0], &mut out);
        assert_eq!(out, vec![10.0 - 1.0 - 8.0, 20.0]);
    }

    /// The bucketed order is a permutation of the slots in (column, row) order, as a
    /// comparison sort of the pairs gives it, on a pattern with repeated entries.
    #[test]
    fn slots_come_in_column_major_order() {
        let mut p = Pattern::default();
        let mut seed = 11u64;
        for _ in 0..2000 {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            p.add(((seed >> 33) % 97) as usize, ((seed >> 17) % 53) as usize);
        }
        let order = p.column_major_order(53);
        let mut seen = vec![false; p.len()];
        order.iter().for_each(|&k| seen[k] = true);
        assert!(seen.iter().all(|&s| s));
        let keys: Vec<(usize, usize)> = order.iter().map(|&k| (p.cols[k], p.rows[k])).collect();
        let mut sorted = keys.clone();
        sorted.sort();
        assert_eq!(keys, sorted);
    }

    #[test]
    fn duplicate_slots_add_and_pattern_is_column_major() {
        let mut p = Pattern::default();
        let a = p.add(1, 0);
        let b = p.add(0, 1);
        let c = p.add(1, 0);
        let d = p.add(0, 0);
        let (m, map) = p.compress(2, 2);
        let mut v = Values::new(map, m.nzval.len());
        v.slot[a] = 1.0;
        v.slot[b] = 2.0;
        v.slot[c] = 3.0;
        v.slot[d] = 5.0;
        v.scatter();
        assert_eq!(m.colptr, vec![0, 2, 3]);
        assert_eq!(m.rowval, vec![0, 1, 0]);
        assert_eq!(v.nz, vec![5.0, 4.0, 2.0]);
    }
}
