//! Back ends that implement the side traits with external codes (LIGGGHTS, OpenFOAM).

pub mod liggghts;
pub mod openfoam;
pub mod peer;
