//! Ruiz equilibration and cost scaling of the problem, as Clarabel does them: the solver
//! works on the scaled problem and reports in the caller's.

// Index loops over columns, rows and their entries mirror the compressed-column format;
// iterator chains would hide which index is which.
#![allow(clippy::needless_range_loop)]

use super::QpData;

/// The equilibrated problem: x = D x̂, s = E⁻¹ ŝ, z = E ẑ / c.
#[derive(Default)]
pub(super) struct Scaled {
    pub d: Vec<f64>,
    pub e: Vec<f64>,
    pub c: f64,
    pub p: Vec<f64>,
    pub a: Vec<f64>,
    pub q: Vec<f64>,
    pub b: Vec<f64>,
}

/// Ruiz equilibration of [P Aᵀ; A 0] (column scaling D, row scaling E, each clamped to
/// [1e-4, 1e4]) and a cost scaling c, as Clarabel does it.
pub(super) fn equilibrate(data: &QpData, passes: u32) -> Scaled {
    let (n, m) = (data.a.n, data.a.m);
    let (p, a) = (data.p, data.a);
    let mut d = vec![1.0; n];
    let mut e = vec![1.0; m];
    let clamp = |v: f64| v.clamp(1e-4, 1e4);
    let inv_sqrt = |v: f64| if v > 1e-12 { 1.0 / v.sqrt() } else { 1.0 };
    for _ in 0..passes {
        let mut col = vec![0.0f64; n];
        let mut row = vec![0.0f64; m];
        for c in 0..n {
            for k in p.colptr[c]..p.colptr[c + 1] {
                let r = p.rowval[k];
                if r > c {
                    continue;
                }
                let v = (p.nzval[k] * d[r] * d[c]).abs();
                col[c] = col[c].max(v);
                col[r] = col[r].max(v);
            }
            for k in a.colptr[c]..a.colptr[c + 1] {
                let r = a.rowval[k];
                let v = (a.nzval[k] * e[r] * d[c]).abs();
                col[c] = col[c].max(v);
                row[r] = row[r].max(v);
            }
        }
        for c in 0..n {
            d[c] = clamp(d[c] * inv_sqrt(col[c]));
        }
        for r in 0..m {
            e[r] = clamp(e[r] * inv_sqrt(row[r]));
        }
    }
    let ps: Vec<f64> = (0..n)
        .flat_map(|c| (p.colptr[c]..p.colptr[c + 1]).map(move |k| (c, k)))
        .map(|(c, k)| p.nzval[k] * d[p.rowval[k]] * d[c])
        .collect();
    let qs: Vec<f64> = (0..n).map(|i| data.q[i] * d[i]).collect();
    let mut col = vec![0.0f64; n];
    for c in 0..n {
        for k in p.colptr[c]..p.colptr[c + 1] {
            let r = p.rowval[k];
            if r <= c {
                col[c] = col[c].max(ps[k].abs());
                col[r] = col[r].max(ps[k].abs());
            }
        }
    }
    let mean_col = col.iter().sum::<f64>() / n.max(1) as f64;
    let qmax = qs.iter().fold(0.0f64, |acc, v| acc.max(v.abs()));
    let c = clamp(1.0 / mean_col.max(qmax).max(1e-12));
    Scaled {
        p: ps.iter().map(|v| v * c).collect(),
        q: qs.iter().map(|v| v * c).collect(),
        a: (0..n)
            .flat_map(|col| (a.colptr[col]..a.colptr[col + 1]).map(move |k| (col, k)))
            .map(|(col, k)| a.nzval[k] * e[a.rowval[k]] * d[col])
            .collect(),
        b: (0..m).map(|r| data.b[r] * e[r]).collect(),
        d,
        e,
        c,
    }
}
