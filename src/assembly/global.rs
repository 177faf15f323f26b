//! Scatter of element matrices into global band matrices. Knows DOF maps, not physics.

use crate::linalg::BandMatrix;

/// Adds an element matrix, given its local-to-global equation map (`None`: restrained DOF).
pub fn add_element<const N: usize>(
    global: &mut BandMatrix,
    equations: &[Option<usize>; N],
    local: &[[f64; N]; N],
) {
    for (a, ea) in equations.iter().enumerate() {
        let Some(i) = *ea else { continue };
        for (b, eb) in equations.iter().enumerate().take(a + 1) {
            let Some(j) = *eb else { continue };
            if local[a][b] != 0.0 {
                global.add(i, j, local[a][b]);
            }
        }
    }
}

/// Adds an element load vector.
pub fn add_load<const N: usize>(
    global: &mut [f64],
    equations: &[Option<usize>; N],
    local: &[f64; N],
) {
    for (e, f) in equations.iter().zip(local) {
        if let Some(i) = *e {
            global[i] += f;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn restrained_dofs_are_skipped_and_overlaps_add() {
        let mut g = BandMatrix::zeros(2, 1);
        let k = [[2.0, -2.0], [-2.0, 2.0]];
        add_element(&mut g, &[None, Some(0)], &k);
        add_element(&mut g, &[Some(0), Some(1)], &k);
        assert_eq!(g.get(0, 0), 4.0);
        assert_eq!(g.get(0, 1), -2.0);
        assert_eq!(g.get(1, 1), 2.0);
    }
}
