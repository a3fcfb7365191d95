//! The KKT matrix's pattern: the upper triangle of [P + diag, Aᵀ; 0, diag] (variables, then
//! rows), and where each entry of P, A and the diagonal sits in it.

// Index loops over columns, rows and their entries mirror the compressed-column format;
// iterator chains would hide which index is which.
#![allow(clippy::needless_range_loop)]

use clarabel::algebra::CscMatrix;

/// Where each entry of P, A and the diagonal sits in the KKT matrix's upper triangle.
pub(super) struct KktMap {
    pub p: Vec<usize>,
    pub a: Vec<usize>,
    pub diag_x: Vec<usize>,
    pub diag_z: Vec<usize>,
}

/// The upper triangle of [P + diag, Aᵀ; 0, diag] (variables, then rows) with every diagonal
/// entry present, and where P's, A's and the diagonal's entries sit in it.
pub(super) fn kkt_pattern(p: &CscMatrix<f64>, a: &CscMatrix<f64>) -> (CscMatrix<f64>, KktMap) {
    let (n, m) = (a.n, a.m);
    let mut rows_of: Vec<Vec<(usize, usize)>> = vec![Vec::new(); m];
    for c in 0..n {
        for k in a.colptr[c]..a.colptr[c + 1] {
            rows_of[a.rowval[k]].push((c, k));
        }
    }
    let mut colptr = vec![0usize];
    let mut rowval = Vec::new();
    let mut map = KktMap {
        p: vec![usize::MAX; p.rowval.len()],
        a: vec![usize::MAX; a.rowval.len()],
        diag_x: vec![0; n],
        diag_z: vec![0; m],
    };
    for c in 0..n {
        let mut has_diag = false;
        for k in p.colptr[c]..p.colptr[c + 1] {
            let r = p.rowval[k];
            if r > c {
                continue;
            }
            if r == c {
                has_diag = true;
                map.diag_x[c] = rowval.len();
            }
            map.p[k] = rowval.len();
            rowval.push(r);
        }
        if !has_diag {
            map.diag_x[c] = rowval.len();
            rowval.push(c);
        }
        colptr.push(rowval.len());
    }
    for (r, entries) in rows_of.iter_mut().enumerate() {
        entries.sort_unstable();
        for &(c, k) in entries.iter() {
            map.a[k] = rowval.len();
            rowval.push(c);
        }
        map.diag_z[r] = rowval.len();
        rowval.push(n + r);
        colptr.push(rowval.len());
    }
    let nz = rowval.len();
    (
        CscMatrix::new(n + m, n + m, colptr, rowval, vec![0.0; nz]),
        map,
    )
}
