//! Element matrices: pure functions of element data, with no global indices.

pub mod beam;
pub mod spring;
