//! Nodes, elements and degree-of-freedom numbering of the rail. No physics here.
//!
//! Each node carries three DOFs of a planar beam: axial `u`, vertical `w` (up) and rotation
//! `θ = dw/dx`. The numbering puts all axial DOFs first and the `(w, θ)` pairs after them, node
//! by node. In a straight rail the axial and bending blocks do not couple, so this order gives
//! the global matrices a half-bandwidth of 3 (the element's `(w₁, θ₁, w₂, θ₂)`) instead of the 5
//! of a node-by-node `(u, w, θ)` order: the band solves cost 40 % less.

use crate::case::Line;

/// A degree of freedom at a node.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Dof {
    /// Axial displacement \[m\].
    Axial,
    /// Vertical displacement, positive up \[m\].
    Vertical,
    /// Rotation of the cross-section \[rad\].
    Rotation,
}

/// Two-node beam element.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Element {
    /// Node indices, left then right.
    pub nodes: [usize; 2],
    /// Element length \[m\].
    pub length: f64,
}

/// The rail mesh: nodes along `x`, elements between consecutive nodes, supports at nodes.
#[derive(Debug, Clone, PartialEq)]
pub struct RailMesh {
    /// Node coordinates along the line \[m\], increasing.
    pub node_x: Vec<f64>,
    /// Elements in order along the line.
    pub elements: Vec<Element>,
    /// Node index of each support, in order.
    pub support_nodes: Vec<usize>,
}

impl RailMesh {
    /// Uniform mesh: `elements_per_span` equal elements in each span.
    pub fn uniform(line: &Line) -> Self {
        let per = line.elements_per_span;
        let n_elements = line.n_spans * per;
        let h = line.span_length / per as f64;
        // Nodes at support positions are placed exactly at i · span_length.
        let node_x = (0..=n_elements)
            .map(|i| (i / per) as f64 * line.span_length + (i % per) as f64 * h)
            .collect::<Vec<_>>();
        let elements = (0..n_elements)
            .map(|e| Element {
                nodes: [e, e + 1],
                length: node_x[e + 1] - node_x[e],
            })
            .collect();
        RailMesh {
            node_x,
            elements,
            support_nodes: (0..=line.n_spans).map(|s| s * per).collect(),
        }
    }

    /// Mesh of a line with nodes at its supports and at every position of `features` (point
    /// masses, ends of rail segments), each span divided into elements close to the requested
    /// size `h = span / elements_per_span`.
    ///
    /// Within a span the features split it into gaps; a gap of length `d` gets
    /// `max(1, round(d / h))` equal elements, so every element is between `h/2` and `3h/2` long
    /// except in a gap shorter than `h/2`, i.e. where two features (or a feature and a support)
    /// are themselves closer than `h/2`: that element is the gap itself. Features within
    /// `1e-9 ×` the span of a support or of each other share its node. A span without features
    /// gets exactly the nodes of [`RailMesh::uniform`], bit for bit.
    pub fn with_features(line: &Line, features: &[f64]) -> Self {
        let supports = line.support_positions();
        let per = line.elements_per_span;
        let mut features: Vec<f64> = features.to_vec();
        features.sort_by(f64::total_cmp);
        let mut node_x = Vec::with_capacity(line.n_spans * per + features.len() + 1);
        let mut support_nodes = Vec::with_capacity(line.n_spans + 1);
        let mut next = 0;
        for (s, &span) in line.span_lengths.iter().enumerate() {
            let (a, b) = (supports[s], supports[s + 1]);
            let tol = 1e-9 * span;
            let mut inner: Vec<f64> = Vec::new();
            while next < features.len() && features[next] < b - tol {
                let x = features[next];
                next += 1;
                if x > a + tol && inner.last().is_none_or(|&p| x > p + tol) {
                    inner.push(x);
                }
            }
            support_nodes.push(node_x.len());
            let h = span / per as f64;
            if inner.is_empty() {
                node_x.extend((0..per).map(|j| a + j as f64 * h));
                continue;
            }
            let mut left = a;
            for &right in inner.iter().chain(std::iter::once(&b)) {
                let d = right - left;
                let n = ((d / h).round() as usize).max(1);
                let step = d / n as f64;
                node_x.extend((0..n).map(|j| left + j as f64 * step));
                left = right;
            }
        }
        support_nodes.push(node_x.len());
        node_x.push(supports[line.n_spans]);
        let elements = node_x
            .windows(2)
            .enumerate()
            .map(|(e, w)| Element {
                nodes: [e, e + 1],
                length: w[1] - w[0],
            })
            .collect();
        RailMesh {
            node_x,
            elements,
            support_nodes,
        }
    }

    /// The node nearest to `x`.
    pub fn nearest_node(&self, x: f64) -> usize {
        let i = self.node_x.partition_point(|&nx| nx < x);
        match i {
            0 => 0,
            i if i == self.node_x.len() => i - 1,
            i if x - self.node_x[i - 1] <= self.node_x[i] - x => i - 1,
            i => i,
        }
    }

    /// Number of nodes.
    pub fn n_nodes(&self) -> usize {
        self.node_x.len()
    }

    /// The element containing `x` and the local coordinate `ξ ∈ [0, 1]` in it; `x` outside the
    /// rail is clamped to its ends (the contact point never leaves the rail).
    pub fn locate(&self, x: f64) -> (usize, f64) {
        self.element_after(self.node_x.partition_point(|&nx| nx <= x), x)
    }

    /// [`RailMesh::locate`], the search started at element `near` (where a nearby point is):
    /// the same answer, from a look at one or two nodes when `x` is in that element or a
    /// neighbour. Why: a contact point moves by less than an element per step, and the binary
    /// search over the nodes, its loads dependent on each other, cost about 6 % of a study's
    /// time (session 19). Anywhere else, the binary search.
    pub fn locate_near(&self, x: f64, near: usize) -> (usize, f64) {
        let nodes = &self.node_x;
        // `k` ends as the number of nodes at or before `x`: what `locate` counts (a NaN `x`
        // is at or before none, as there).
        let at_or_before = |node: usize| nodes[node] <= x;
        let too_far = |k: usize| k > 0 && !at_or_before(k - 1);
        let too_near = |k: usize| k < nodes.len() && at_or_before(k);
        let mut k = (near + 1).min(nodes.len());
        for _ in 0..2 {
            if too_far(k) {
                k -= 1;
            } else if too_near(k) {
                k += 1;
            }
        }
        if too_far(k) || too_near(k) {
            return self.locate(x);
        }
        self.element_after(k, x)
    }

    /// The element and `ξ` of `x` from `k`, the number of nodes at or before it.
    fn element_after(&self, k: usize, x: f64) -> (usize, f64) {
        let e = k.saturating_sub(1).min(self.elements.len() - 1);
        let el = &self.elements[e];
        let xi = ((x - self.node_x[el.nodes[0]]) / el.length).clamp(0.0, 1.0);
        (e, xi)
    }
}

/// Equation number of each (node, DOF), or `None` where the DOF is restrained.
#[derive(Debug, Clone, PartialEq)]
pub struct DofMap {
    equations: Vec<[Option<usize>; 3]>,
    n_equations: usize,
}

fn slot(d: Dof) -> usize {
    match d {
        Dof::Axial => 0,
        Dof::Vertical => 1,
        Dof::Rotation => 2,
    }
}

impl DofMap {
    /// Numbers the free DOFs of `n_nodes` nodes: axial block first, then `(w, θ)` node by node.
    pub fn new(n_nodes: usize, restrained: &[(usize, Dof)]) -> Self {
        let mut free = vec![[true; 3]; n_nodes];
        for &(node, dof) in restrained {
            free[node][slot(dof)] = false;
        }
        let mut equations = vec![[None; 3]; n_nodes];
        let mut next = 0;
        for (eq, f) in equations.iter_mut().zip(&free) {
            if f[0] {
                eq[0] = Some(next);
                next += 1;
            }
        }
        for (eq, f) in equations.iter_mut().zip(&free) {
            for s in 1..3 {
                if f[s] {
                    eq[s] = Some(next);
                    next += 1;
                }
            }
        }
        DofMap {
            equations,
            n_equations: next,
        }
    }

    /// The rail's DOF map: axial DOF restrained at the first node (the section's anchor).
    pub fn rail(mesh: &RailMesh) -> Self {
        Self::rail_with(mesh, &[])
    }

    /// The rail's DOF map with the further restraints `extra` (end conditions).
    pub fn rail_with(mesh: &RailMesh, extra: &[(usize, Dof)]) -> Self {
        let mut restrained = vec![(0, Dof::Axial)];
        restrained.extend_from_slice(extra);
        Self::new(mesh.n_nodes(), &restrained)
    }

    /// The rail's DOF map for the vertical problem alone: every axial DOF restrained. Exact
    /// when the axial block decouples (a straight rail under vertical loads, see
    /// [`crate::assembly::RailModel::axial_decoupled`]): the axial response is then zero.
    pub fn rail_vertical(mesh: &RailMesh) -> Self {
        Self::rail_vertical_with(mesh, &[])
    }

    /// [`DofMap::rail_vertical`] with the further restraints `extra` (end conditions).
    pub fn rail_vertical_with(mesh: &RailMesh, extra: &[(usize, Dof)]) -> Self {
        let mut restrained: Vec<_> = (0..mesh.n_nodes()).map(|n| (n, Dof::Axial)).collect();
        restrained.extend_from_slice(extra);
        Self::new(mesh.n_nodes(), &restrained)
    }

    /// Vertical DOFs of a chain of nodes whose last node is tied to the first (a periodic
    /// cell): for the modes of a repeated span.
    pub fn periodic_vertical(n_nodes: usize) -> Self {
        let mut equations: Vec<[Option<usize>; 3]> = (0..n_nodes)
            .map(|i| [None, Some(2 * i), Some(2 * i + 1)])
            .collect();
        if n_nodes > 1 {
            equations[n_nodes - 1] = equations[0];
        }
        let n_equations = 2 * n_nodes.saturating_sub(1).max(1);
        DofMap {
            equations,
            n_equations,
        }
    }

    /// Number of free DOFs (unknowns).
    pub fn n_equations(&self) -> usize {
        self.n_equations
    }

    /// Equation number of `dof` at `node`.
    pub fn equation(&self, node: usize, dof: Dof) -> Option<usize> {
        self.equations[node][slot(dof)]
    }

    /// Equations of a beam element in local order `(u₁, w₁, θ₁, u₂, w₂, θ₂)`.
    pub fn beam_equations(&self, e: &Element) -> [Option<usize>; 6] {
        let [a, b] = e.nodes.map(|n| self.equations[n]);
        [a[0], a[1], a[2], b[0], b[1], b[2]]
    }

    /// Half-bandwidth of matrices assembled from `elements` with this map.
    pub fn bandwidth(&self, elements: &[Element]) -> usize {
        elements
            .iter()
            .map(|e| {
                let eqs = self.beam_equations(e);
                let axial = [eqs[0], eqs[3]].into_iter().flatten();
                let bending = [eqs[1], eqs[2], eqs[4], eqs[5]].into_iter().flatten();
                spread(axial).max(spread(bending))
            })
            .max()
            .unwrap_or(0)
    }
}

fn spread(eqs: impl Iterator<Item = usize> + Clone) -> usize {
    let (lo, hi) = eqs.fold((usize::MAX, 0), |(lo, hi), e| (lo.min(e), hi.max(e)));
    hi.saturating_sub(lo)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `locate_near` gives `locate`'s answer, a binary search over the nodes, from any
    /// starting element: at and around the nodes, inside elements, off both ends, NaN.
    #[test]
    fn locating_from_a_nearby_element_gives_the_binary_searchs_answer() {
        let mut l = Line::uniform(8.1, 6, 5);
        l.span_lengths = vec![8.1, 6.0, 9.6, 7.2, 8.1, 5.4];
        let mesh = RailMesh::uniform(&l);
        let n = mesh.elements.len();
        let mut points = vec![-1.0, f64::NAN, f64::INFINITY, 1e9];
        for &nx in &mesh.node_x {
            points.extend([nx, nx - 1e-9, nx + 1e-9, nx.next_up(), nx.next_down()]);
        }
        points.extend((0..500).map(|k| k as f64 * 0.1));
        for &x in &points {
            let expected = mesh.locate(x);
            for near in (0..n).chain([n + 3]) {
                let got = mesh.locate_near(x, near);
                assert_eq!(got.0, expected.0, "x = {x}, near = {near}");
                assert_eq!(
                    got.1.to_bits(),
                    expected.1.to_bits(),
                    "x = {x}, near = {near}"
                );
            }
        }
    }

    fn line() -> Line {
        Line::uniform(8.0, 3, 4)
    }

    #[test]
    fn features_get_nodes_and_elements_stay_near_the_requested_size() {
        let mut l = Line::uniform(8.1, 30, 8);
        let uniform = RailMesh::uniform(&l);
        assert_eq!(RailMesh::with_features(&l, &[]), uniform);
        l.span_lengths = vec![8.1; 30];
        assert_eq!(RailMesh::with_features(&l, &[]), uniform);
        // Joints every 12 m from 5 m, not aligned with the 8.1 m supports.
        let joints: Vec<f64> = (0..20).map(|k| 5.0 + 12.0 * k as f64).collect();
        let m = RailMesh::with_features(&l, &joints);
        let h = 8.1 / 8.0;
        for &x in &joints {
            assert_eq!(m.node_x[m.nearest_node(x)], x);
        }
        for (i, &n) in m.support_nodes.iter().enumerate() {
            assert_eq!(m.node_x[n], uniform.node_x[uniform.support_nodes[i]]);
        }
        let hard = |n: usize| joints.contains(&m.node_x[n]) || m.support_nodes.contains(&n);
        let mut short = 0;
        for e in &m.elements {
            assert!(e.length <= 1.5 * h, "{e:?}");
            if e.length < 0.5 * h {
                // only between two features/supports that are themselves that close
                assert!(hard(e.nodes[0]) && hard(e.nodes[1]), "{e:?}");
                short += 1;
            }
        }
        // Exactly as many short elements as joints standing closer than h/2 to a support.
        let close = joints
            .iter()
            .filter(|&&x| (0..=30).any(|i| (x - i as f64 * 8.1).abs() < 0.5 * h))
            .count();
        assert_eq!(short, close);
        // A feature on a support shares its node.
        let m = RailMesh::with_features(&l, &[16.2]);
        assert_eq!(m.n_nodes(), uniform.n_nodes());
    }

    #[test]
    fn supports_sit_on_nodes_at_span_ends() {
        let m = RailMesh::uniform(&line());
        assert_eq!(m.n_nodes(), 13);
        assert_eq!(m.support_nodes, vec![0, 4, 8, 12]);
        assert_eq!(m.node_x[8], 16.0);
        assert!(m.elements.iter().all(|e| (e.length - 2.0).abs() < 1e-12));
    }

    #[test]
    fn locate_finds_element_and_local_coordinate() {
        let m = RailMesh::uniform(&line());
        assert_eq!(m.locate(0.0), (0, 0.0));
        assert_eq!(m.locate(3.0), (1, 0.5));
        assert_eq!(m.locate(24.0), (11, 1.0));
        assert_eq!(m.locate(30.0), (11, 1.0));
    }

    #[test]
    fn blocked_numbering_gives_bandwidth_three() {
        let m = RailMesh::uniform(&line());
        let d = DofMap::rail(&m);
        assert_eq!(d.n_equations(), 3 * 13 - 1);
        assert_eq!(d.bandwidth(&m.elements), 3);
        assert_eq!(d.equation(0, Dof::Axial), None);
        assert_eq!(d.equation(0, Dof::Vertical), Some(12));
    }
}
