//! Spring-damper and lumped-mass elements (the paper's Equations 2–3), for the rail supports and
//! the pantograph chain. A two-node spring of stiffness `k` has `k · [1, −1; −1, 1]`; with its
//! second node on the ground only `k` on the first node's diagonal remains.

/// A 2 × 2 element matrix.
pub type Matrix2 = [[f64; 2]; 2];

/// Two-node spring (or damper) matrix `k · [1, −1; −1, 1]`.
pub fn two_node(k: f64) -> Matrix2 {
    [[k, -k], [-k, k]]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spring_has_translation_in_its_null_space() {
        let k = two_node(3.5);
        assert_eq!(k[0][0] + k[0][1], 0.0);
        assert_eq!(k[1][0] + k[1][1], 0.0);
    }
}
