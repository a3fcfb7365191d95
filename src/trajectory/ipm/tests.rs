//! The method against Clarabel on random QPs, its starts, and its typed errors.

use super::*;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SupportedConeT};
use rand::{RngExt, SeedableRng};

/// A random strictly convex QP with equalities and inequalities, feasible by construction.
fn random_qp(seed: u64, n: usize, m_eq: usize, m_in: usize) -> Problem {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    // P = LLᵀ + I with a banded L, upper triangle.
    let mut dense = vec![vec![0.0; n]; n];
    for i in 0..n {
        dense[i][i] += 2.0;
        for j in i.saturating_sub(2)..i {
            let l: f64 = rng.random_range(-0.5..0.5);
            dense[i][j] += l;
            dense[j][i] = dense[i][j];
        }
    }
    let mut pc = vec![0];
    let (mut pr, mut pv) = (Vec::new(), Vec::new());
    for c in 0..n {
        for r in 0..=c {
            if dense[r][c] != 0.0 {
                pr.push(r);
                pv.push(dense[r][c]);
            }
        }
        pc.push(pr.len());
    }
    let p = CscMatrix::new(n, n, pc, pr, pv);
    let q: Vec<f64> = (0..n).map(|_| rng.random_range(-10.0..10.0)).collect();
    let m = m_eq + m_in;
    let x0: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
    let mut cols: Vec<Vec<(usize, f64)>> = vec![Vec::new(); n];
    let mut ax = vec![0.0; m];
    for r in 0..m {
        for _ in 0..3 {
            let c = rng.random_range(0..n);
            if cols[c].iter().any(|e| e.0 == r) {
                continue;
            }
            let v: f64 = rng.random_range(-3.0..3.0) * 10f64.powi(rng.random_range(-2..3));
            cols[c].push((r, v));
            ax[r] += v * x0[c];
        }
    }
    let mut ac = vec![0];
    let (mut ar, mut av) = (Vec::new(), Vec::new());
    for col in cols.iter_mut() {
        col.sort_by_key(|e| e.0);
        for &(r, v) in col.iter() {
            ar.push(r);
            av.push(v);
        }
        ac.push(ar.len());
    }
    let a = CscMatrix::new(m, n, ac, ar, av);
    let b: Vec<f64> = (0..m)
        .map(|r| {
            if r < m_eq {
                ax[r]
            } else {
                ax[r] + rng.random_range(0.0..1.0)
            }
        })
        .collect();
    (p, q, a, b)
}

/// A problem of P (upper triangle), q, A and b.
pub(crate) type Problem = (CscMatrix<f64>, Vec<f64>, CscMatrix<f64>, Vec<f64>);

/// The solver's view of `qp`.
pub(crate) fn as_data(qp: &Problem) -> QpData<'_> {
    QpData {
        p: &qp.0,
        q: &qp.1,
        a: &qp.2,
        b: &qp.3,
    }
}

/// Tolerances of 1e-10, for solutions compared at 1e-6.
pub(crate) fn tight() -> IpmSettings {
    IpmSettings {
        tol_feas: 1e-10,
        tol_gap_abs: 1e-10,
        tol_gap_rel: 1e-10,
        ..IpmSettings::default()
    }
}

/// Equality and inequality rows of the random problems the comparisons take.
const EQUALITIES: usize = 5;
const INEQUALITIES: usize = 40;

/// The random problem of `seed` (30 + seed variables) and the method solved on it to 1e-10
/// from Mehrotra's start.
fn solved_random(seed: u64) -> (Problem, QpIpm) {
    let qp = random_qp(seed, 30 + seed as usize, EQUALITIES, INEQUALITIES);
    let data = as_data(&qp);
    let mut ipm = QpIpm::new(&data, EQUALITIES, None, tight()).unwrap();
    assert_eq!(ipm.solve(&data), IpmStatus::Solved, "seed {seed}");
    (qp, ipm)
}

/// The method's x and z on `qp` against Clarabel's, both to 1e-10.
fn assert_matches_clarabel(qp: &Problem, ipm: &QpIpm, what: &str) {
    let (p, q, a, b) = qp;
    let cones = [
        SupportedConeT::ZeroConeT(EQUALITIES),
        SupportedConeT::NonnegativeConeT(a.m - EQUALITIES),
    ];
    let settings = DefaultSettings {
        verbose: false,
        tol_feas: 1e-10,
        tol_gap_abs: 1e-10,
        tol_gap_rel: 1e-10,
        ..DefaultSettings::default()
    };
    let mut cl = DefaultSolver::new(p, q, a, b, &cones, settings).unwrap();
    cl.solve();
    let dx = ipm
        .x
        .iter()
        .zip(&cl.solution.x)
        .fold(0.0f64, |m, (u, v)| m.max((u - v).abs()));
    let dz = ipm
        .z
        .iter()
        .zip(&cl.solution.z)
        .fold(0.0f64, |m, (u, v)| m.max((u - v).abs()));
    let zmax = cl.solution.z.iter().fold(1.0f64, |m, v| m.max(v.abs()));
    assert!(dx < 1e-6, "{what}: x differs by {dx:e}");
    assert!(
        dz < 1e-6 * zmax,
        "{what}: z differs by {dz:e} (max |z| {zmax:e})"
    );
}

#[test]
fn solutions_match_clarabels_on_random_problems() {
    for seed in 0..20 {
        let (qp, mut ipm) = solved_random(seed);
        assert_matches_clarabel(&qp, &ipm, &format!("seed {seed}"));
        // The same solve again (values reloaded) gives the same point.
        let x1 = ipm.x.clone();
        ipm.solve(&as_data(&qp));
        assert_eq!(x1, ipm.x);
    }
}

/// `qp` with the box |x_i| ≤ `half_width` as two single-entry rows per variable after its
/// rows: the rows the method keeps out of its KKT matrix.
fn with_box(qp: &Problem, half_width: f64) -> Problem {
    let (p, q, a, b) = qp;
    let (mut colptr, mut rowval, mut nzval) = (vec![0], Vec::new(), Vec::new());
    for c in 0..a.n {
        for k in a.colptr[c]..a.colptr[c + 1] {
            rowval.push(a.rowval[k]);
            nzval.push(a.nzval[k]);
        }
        rowval.extend([a.m + 2 * c, a.m + 2 * c + 1]);
        nzval.extend([1.0, -1.0]);
        colptr.push(rowval.len());
    }
    let boxed = CscMatrix::new(a.m + 2 * a.n, a.n, colptr, rowval, nzval);
    let mut b = b.clone();
    b.extend(std::iter::repeat_n(half_width, 2 * a.n));
    (p.clone(), q.clone(), boxed, b)
}

#[test]
fn solutions_with_active_bounds_match_clarabels() {
    // The random points lie in [−1, 1] and the unconstrained optima up to ±5: a box of
    // ±1.5 binds on about half of the variables, from both sides.
    let mut active = 0;
    for seed in 0..10 {
        let qp = with_box(
            &random_qp(seed, 30 + seed as usize, EQUALITIES, INEQUALITIES),
            1.5,
        );
        let data = as_data(&qp);
        let mut ipm = QpIpm::new(&data, EQUALITIES, None, tight()).unwrap();
        assert_eq!(ipm.solve(&data), IpmStatus::Solved, "seed {seed}");
        assert_matches_clarabel(&qp, &ipm, &format!("boxed seed {seed}"));
        active += ipm
            .x
            .iter()
            .filter(|x| (x.abs() - 1.5).abs() < 1e-6)
            .count();
    }
    assert!(active > 50, "{active} bounds active");
}

/// A solve started from a neighbouring problem's solution (the SCP's next subproblem)
/// ends at the cold solve's point, in fewer iterations over the set.
#[test]
fn a_start_from_a_neighbours_solution_reaches_the_same_point() {
    let (mut cold_its, mut warm_its) = (0, 0);
    for seed in 0..20 {
        let (qp, mut ipm) = solved_random(seed);
        let (q, data) = (&qp.1, as_data(&qp));
        let (x0, z0) = (ipm.x.clone(), ipm.z.clone());
        // The neighbour: the cost moved by 1 %.
        let q2: Vec<f64> = q
            .iter()
            .enumerate()
            .map(|(i, v)| v + 0.01 * v.abs() * ((i % 3) as f64 - 1.0))
            .collect();
        let near = QpData { q: &q2, ..data };
        assert_eq!(ipm.solve(&near), IpmStatus::Solved, "seed {seed}");
        let (x_cold, it_cold) = (ipm.x.clone(), ipm.iterations);
        let start = Start::Given {
            x: &x0,
            z: &z0,
            floor: 1e-2,
        };
        assert_eq!(
            ipm.solve_from(&near, start),
            Ok(IpmStatus::Solved),
            "seed {seed}"
        );
        let dx = ipm
            .x
            .iter()
            .zip(&x_cold)
            .fold(0.0f64, |m, (u, v)| m.max((u - v).abs()));
        let xmax = x_cold.iter().fold(1.0f64, |m, v| m.max(v.abs()));
        assert!(
            dx < 1e-6 * xmax,
            "seed {seed}: x differs by {dx:e} (max |x| {xmax:e})"
        );
        cold_its += it_cold;
        warm_its += ipm.iterations;
    }
    assert!(
        warm_its < cold_its,
        "{warm_its} iterations warm, {cold_its} cold"
    );
}

#[test]
fn a_start_of_the_wrong_size_is_refused() {
    let (p, q, a, b) = random_qp(1, 10, 2, 5);
    let data = QpData {
        p: &p,
        q: &q,
        a: &a,
        b: &b,
    };
    let mut ipm = QpIpm::new(&data, 2, None, IpmSettings::default()).unwrap();
    let start = Start::Given {
        x: &[0.0; 9],
        z: &[0.0; 7],
        floor: 1.0,
    };
    assert_eq!(
        ipm.solve_from(&data, start),
        Err(IpmError::StartDimensions {
            x: 9,
            z: 7,
            n: 10,
            m: 7
        })
    );
}

#[test]
fn mismatched_dimensions_are_refused_with_the_sizes() {
    let (p, q, a, b) = random_qp(1, 10, 2, 5);
    let short = &b[..6];
    let data = QpData {
        p: &p,
        q: &q,
        a: &a,
        b: short,
    };
    let err = QpIpm::new(&data, 2, None, IpmSettings::default()).err();
    assert_eq!(
        err,
        Some(IpmError::Dimensions {
            p: 10,
            q: 10,
            m: 7,
            n: 10,
            b: 6,
            n_eq: 2
        })
    );
    let data = QpData {
        p: &p,
        q: &q,
        a: &a,
        b: &b,
    };
    let bad_order = Some(vec![0; 17]);
    let err = QpIpm::new(&data, 2, bad_order, IpmSettings::default()).err();
    assert!(matches!(err, Some(IpmError::Factorization(_))), "{err:?}");
}
