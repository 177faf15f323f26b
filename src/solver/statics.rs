//! Static equilibrium `K u = f`.

use super::SolveError;
use crate::assembly::Structure;

/// Static displacement of `structure` under `load`.
pub fn displacement(structure: &Structure, load: &[f64]) -> Result<Vec<f64>, SolveError> {
    let mut u = load.to_vec();
    structure.stiffness.factorize()?.solve_in_place(&mut u);
    Ok(u)
}
