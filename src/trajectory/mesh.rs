//! The hp mesh: segments of the normalized time s ∈ [0, 1], each with its own number of
//! Legendre–Gauss collocation points (GPOPS-II style; see docs/numerics.md for why one global
//! interval is too dense for Clarabel).

use super::legendre::{barycentric_weights, differentiation_matrix, gauss_points};

/// Segment break points in s ∈ [0, 1] and the number of Gauss points of each segment.
#[derive(Debug, Clone, PartialEq)]
pub struct Mesh {
    /// Break points, ascending, first 0 and last 1 (length segments + 1).
    pub breaks: Vec<f64>,
    /// Gauss points per segment.
    pub nodes: Vec<usize>,
}

/// Why a mesh is not usable.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MeshError {
    /// Breaks and node counts do not match, or are not ascending from 0 to 1.
    #[error("mesh breaks must ascend from 0 to 1 with one more break than segments: {0}")]
    Breaks(String),
    /// A segment without collocation points.
    #[error("every segment needs at least one collocation point")]
    EmptySegment,
}

impl Mesh {
    /// `segments` equal segments with `nodes_each` Gauss points each.
    pub fn uniform(segments: usize, nodes_each: usize) -> Self {
        Self {
            breaks: (0..=segments).map(|k| k as f64 / segments as f64).collect(),
            nodes: vec![nodes_each; segments],
        }
    }

    /// `segments` equal segments sharing `total_nodes` Gauss points as evenly as possible
    /// (the first segments take one more), e.g. 9 segments and 89 nodes: 8 × 10 + 1 × 9.
    pub fn uniform_total(segments: usize, total_nodes: usize) -> Self {
        let base = total_nodes / segments;
        let extra = total_nodes % segments;
        Self {
            breaks: (0..=segments).map(|k| k as f64 / segments as f64).collect(),
            nodes: (0..segments)
                .map(|k| base + usize::from(k < extra))
                .collect(),
        }
    }

    /// This mesh squeezed into [`fraction`, 1] behind a first segment [0, `fraction`] of
    /// `nodes` Gauss points: a fine start for problems whose fixed initial state may have to
    /// make a fast transient (an online replan's measured attitude and rates), which a
    /// polynomial over a long first segment cannot represent.
    pub fn with_start_segment(&self, fraction: f64, nodes: usize) -> Self {
        let mut breaks = vec![0.0];
        breaks.extend(self.breaks.iter().map(|b| fraction + (1.0 - fraction) * b));
        let last = breaks.len() - 1;
        breaks[last] = 1.0;
        let mut n = vec![nodes];
        n.extend(&self.nodes);
        Self { breaks, nodes: n }
    }

    /// This mesh squeezed into [0, 1 − `fraction`] ahead of `segments` equal segments of
    /// `nodes_each` Gauss points over [1 − `fraction`, 1]: a fine end for a coarse mesh, since
    /// the terminal conditions are met by a fast final manoeuvre (the dive and pull-up that
    /// bleed the last speed) that a polynomial over one long last segment cannot represent.
    pub fn with_end_segments(&self, fraction: f64, segments: usize, nodes_each: usize) -> Self {
        let head = 1.0 - fraction;
        let mut breaks: Vec<f64> = self.breaks.iter().map(|b| head * b).collect();
        breaks.extend((1..=segments).map(|k| head + fraction * k as f64 / segments as f64));
        let last = breaks.len() - 1;
        breaks[last] = 1.0;
        let mut nodes = self.nodes.clone();
        nodes.extend(std::iter::repeat_n(nodes_each, segments));
        Self { breaks, nodes }
    }

    /// Check the mesh.
    pub fn validate(&self) -> Result<(), MeshError> {
        let b = &self.breaks;
        if b.len() != self.nodes.len() + 1
            || b.len() < 2
            || b[0] != 0.0
            || b[b.len() - 1] != 1.0
            || b.windows(2)
                .any(|w| w[1].partial_cmp(&w[0]) != Some(std::cmp::Ordering::Greater))
        {
            return Err(MeshError::Breaks(format!(
                "{b:?} for {} segments",
                self.nodes.len()
            )));
        }
        if self.nodes.contains(&0) {
            return Err(MeshError::EmptySegment);
        }
        Ok(())
    }

    /// Number of segments.
    pub fn segments(&self) -> usize {
        self.nodes.len()
    }

    /// Total number of collocation points.
    pub fn total_nodes(&self) -> usize {
        self.nodes.iter().sum()
    }
}

/// Precomputed data of one segment.
#[derive(Debug, Clone)]
pub(crate) struct Segment {
    /// Index of the segment's first collocation point in the global node list.
    pub first: usize,
    /// Gauss points τ on (−1, 1).
    pub tau: Vec<f64>,
    /// Gauss weights.
    pub w: Vec<f64>,
    /// Differentiation matrix, N × (N+1), supports (−1, τ_1..τ_N).
    pub d: Vec<Vec<f64>>,
    /// Half the segment's length in s: ds/dτ.
    pub half: f64,
    /// Start of the segment in s.
    pub s0: f64,
    /// State interpolation supports (−1, τ_1..τ_N, 1) and their barycentric weights.
    pub state_support: Vec<f64>,
    pub state_bary: Vec<f64>,
    /// Control interpolation barycentric weights on τ_1..τ_N.
    pub control_bary: Vec<f64>,
}

impl Segment {
    /// s of the segment's collocation point `j` (0-based).
    pub fn s_of(&self, j: usize) -> f64 {
        self.s0 + self.half * (self.tau[j] + 1.0)
    }
}

pub(crate) fn build_segments(mesh: &Mesh) -> Vec<Segment> {
    let mut first = 0;
    (0..mesh.segments())
        .map(|k| {
            let n = mesh.nodes[k];
            let (tau, w) = gauss_points(n);
            let d = differentiation_matrix(&tau);
            let mut state_support = vec![-1.0];
            state_support.extend_from_slice(&tau);
            state_support.push(1.0);
            let seg = Segment {
                first,
                state_bary: barycentric_weights(&state_support),
                control_bary: barycentric_weights(&tau),
                state_support,
                tau,
                w,
                d,
                half: 0.5 * (mesh.breaks[k + 1] - mesh.breaks[k]),
                s0: mesh.breaks[k],
            };
            first += n;
            seg
        })
        .collect()
}
