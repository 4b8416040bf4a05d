//! fluidize: a CFD-DEM coupling engine. A scene (one TOML file) is parsed and validated
//! ([`scene`]), turned into a plan of only the effects it calls for ([`plan`]), and run by
//! the [`engine`] with a particle side ([`particles`]) and, later, a fluid side; results go
//! through [`output`].

// Loops over the three axes index several arrays in step (position, box length,
// periodicity); they read better as `for k in 0..3` than as zipped iterators.
#![allow(clippy::needless_range_loop)]

pub mod backends;
pub mod bench;
pub mod bodies;
pub mod case;
pub mod cli;
pub mod compare;
pub mod coupling;
pub mod engine;
pub mod estimate;
pub mod fluid;
pub mod grid;
pub mod machine;
pub mod metrics;
pub mod output;
pub mod particles;
pub mod plan;
pub mod scene;
pub mod stability;
pub mod study;
pub mod vec3;
