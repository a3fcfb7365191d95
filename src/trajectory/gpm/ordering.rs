//! An elimination order for the subproblem's KKT matrix that follows the mesh: each segment's
//! interior (its nodes' states, controls, virtual controls and slacks, and the rows that touch
//! them), then the segment boundaries, the final time last. A segment's interior is coupled
//! to the rest of the chain only through its two boundary points, so eliminating interiors
//! first keeps the fill inside each segment; AMD, which sees no chain, lets neighbouring
//! segments' fill merge (docs/trajectory.md, "An elimination order by segment").

// Index loops over columns, rows and their entries mirror the compressed-column format;
// iterator chains would hide which index is which.
#![allow(clippy::needless_range_loop)]

use super::*;

/// No segment: a boundary point, the final time, or a row that touches only those.
const SEPARATOR: usize = usize::MAX;

impl<const NX: usize, const NU: usize> Gpm<NX, NU> {
    /// A permutation of the KKT indices (the `n` variables, then the `m` rows of `a`) that
    /// eliminates segment by segment, each segment's interior by AMD, then the boundary
    /// points by AMD, the final time last.
    pub(super) fn segment_order(&self, a: &CscMatrix<f64>, p: &CscMatrix<f64>) -> Vec<usize> {
        let (n, m) = (a.n, a.m);
        let group = self.kkt_groups(a);
        let adjacency = kkt_adjacency(a, p);
        let mut order = Vec::with_capacity(n + m);
        let mut shapes = Shapes::default();
        for k in 0..self.n_seg {
            let members: Vec<usize> = (0..n + m).filter(|&v| group[v] == k).collect();
            order.extend(shapes.amd_within(&members, &adjacency));
        }
        let vt = self.vt();
        let separators: Vec<usize> = (0..n + m)
            .filter(|&v| group[v] == SEPARATOR && v != vt)
            .collect();
        order.extend(shapes.amd_within(&separators, &adjacency));
        order.push(vt);
        order
    }

    /// The segment of each KKT index, or [`SEPARATOR`]: variables by the node they belong to,
    /// rows by the first interior variable they touch.
    fn kkt_groups(&self, a: &CscMatrix<f64>) -> Vec<usize> {
        let (n, m) = (a.n, a.m);
        let mut node_segment = vec![0; self.n_nodes];
        for (k, seg) in self.segs.iter().enumerate() {
            for j in 0..seg.tau.len() {
                node_segment[seg.first + j] = k;
            }
        }
        let first_x = self.vx(0, 0);
        let first_u = self.vu(0, 0);
        let first_nu = self.vnu_plus(0);
        let first_slack = self.vslack(0, 0);
        let mut group = vec![SEPARATOR; n + m];
        for (v, g) in group.iter_mut().enumerate().take(n) {
            let node = if v < first_x || v == self.vt() {
                None
            } else if v < first_u {
                Some((v - first_x) / NX)
            } else if v < self.vt() {
                Some((v - first_u) / NU)
            } else if v < first_slack {
                Some(((v - first_nu) % self.n_vc) / NX)
            } else {
                Some((v - first_slack) / self.np.max(1))
            };
            if let Some(node) = node {
                *g = node_segment[node];
            }
        }
        for c in 0..n {
            if group[c] == SEPARATOR {
                continue;
            }
            for k in a.colptr[c]..a.colptr[c + 1] {
                let r = n + a.rowval[k];
                if group[r] == SEPARATOR {
                    group[r] = group[c];
                }
            }
        }
        group
    }
}

/// The KKT matrix's graph [P Aᵀ; A 0] as neighbour lists (no self loops).
fn kkt_adjacency(a: &CscMatrix<f64>, p: &CscMatrix<f64>) -> Vec<Vec<usize>> {
    let n = a.n;
    let mut adj = vec![Vec::new(); n + a.m];
    for c in 0..n {
        for k in p.colptr[c]..p.colptr[c + 1] {
            let r = p.rowval[k];
            if r != c {
                adj[r].push(c);
                adj[c].push(r);
            }
        }
        for k in a.colptr[c]..a.colptr[c + 1] {
            let r = n + a.rowval[k];
            adj[r].push(c);
            adj[c].push(r);
        }
    }
    adj
}

/// The AMD orders of the induced graphs met so far. The segments of a uniform mesh induce the
/// same graph in their local numbering (the same nodes, variables and rows, shifted), and AMD
/// is deterministic, so a segment shaped like an earlier one takes its order without a second
/// run: the same elimination order, for a fraction of the cost (AMD was most of the
/// ordering's).
#[derive(Default)]
struct Shapes(Vec<(Graph, Vec<usize>)>);

/// An induced graph in compressed columns over local indices (`colptr`, `rowval`, with the
/// diagonal).
type Graph = (Vec<usize>, Vec<usize>);

impl Shapes {
    /// `members` in the AMD order of the graph they induce.
    fn amd_within(&mut self, members: &[usize], adjacency: &[Vec<usize>]) -> Vec<usize> {
        let graph = induced_graph(members, adjacency);
        let k = match self.0.iter().position(|(g, _)| *g == graph) {
            Some(k) => k,
            None => {
                let perm = amd_local(members.len(), &graph);
                self.0.push((graph, perm));
                self.0.len() - 1
            }
        };
        self.0[k].1.iter().map(|&i| members[i]).collect()
    }
}

/// The graph `members` induce, in their local numbering.
fn induced_graph(members: &[usize], adjacency: &[Vec<usize>]) -> Graph {
    let mut local = vec![usize::MAX; adjacency.len()];
    for (i, &v) in members.iter().enumerate() {
        local[v] = i;
    }
    let mut colptr = vec![0];
    let mut rowval = Vec::new();
    for &v in members {
        let start = rowval.len();
        rowval.push(local[v]);
        rowval.extend(
            adjacency[v]
                .iter()
                .map(|&u| local[u])
                .filter(|&u| u != usize::MAX),
        );
        rowval[start..].sort_unstable();
        let mut end = start;
        for i in start..rowval.len() {
            if i == start || rowval[i] != rowval[end - 1] {
                rowval[end] = rowval[i];
                end += 1;
            }
        }
        rowval.truncate(end);
        colptr.push(rowval.len());
    }
    (colptr, rowval)
}

/// The AMD order of the local graph on `n` vertices.
fn amd_local(n: usize, (colptr, rowval): &Graph) -> Vec<usize> {
    match amd::order::<usize>(n, colptr, rowval, &amd::Control::default()) {
        Ok((perm, _, _)) => perm,
        // AMD refuses only malformed input; the natural order is still a valid one.
        Err(_) => (0..n).collect(),
    }
}
