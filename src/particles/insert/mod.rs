//! Particle insertion: the initial particles of a scene's `[[particles]]` groups, by
//! random non-overlapping placement, a lattice, or a file; sizes from a fixed diameter or a
//! seeded size distribution; and the rigid clumps of its `[[clumps]]`, placed after them.
//!
//! Groups are inserted in order and never overlap each other. Overlap queries go through a
//! uniform grid hash whose cell is the largest diameter, so each query looks at 27 cells.
//!
//! One file each: the [`groups`] in order, their [`sizes`], [`placement`] in a region,
//! particle [`file`]s, the [`room`] checks made before allocating, the overlap queries of the [`packing`], error [`messages`], the
//! seeded [`rng`], and the clumps: a template's mass properties ([`clump_template`]) and
//! their insertion ([`clumps`]).

pub mod clump_template;
pub mod clumps;
pub mod file;
pub mod groups;
pub mod messages;
pub mod packing;
pub mod placement;
pub mod rng;
pub mod room;
pub mod sizes;
#[cfg(test)]
pub(crate) mod test_scenes;
#[cfg(test)]
mod tests;

pub use file::FILE_OVERLAP_TOLERANCE;
pub use groups::insert_particles;
pub use placement::{ATTEMPTS_PER_PARTICLE, LATTICE_GAP_FACTOR, RANDOM_FILL_LIMIT};
