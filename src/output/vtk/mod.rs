//! VTK XML output for ParaView: particle frames (`.vtp`), fluid frames (`.vti`), both with
//! binary arrays, and the `.pvd` collections that list the frames with their times.
//!
//! The arrays are inline base64 of little-endian bytes (data_array.rs), so every value,
//! `-inf`, NaN and -0.0 included, reads back bit for bit (VTK's ASCII reader took `-inf`
//! for `+inf`), and no number is formatted or parsed: the fluidized bed's particle frame
//! (9,240 particles) is 1.43 MB instead of 1.95 MB of ASCII, its fluid frame 65 kB
//! instead of 133 kB.

mod data_array;
pub mod fluid;
pub mod particles;
pub mod pvd;

pub use fluid::{write_fluid_vti, CellField};
pub use particles::{write_particles_vtp, STANDARD_ARRAYS};
pub use pvd::{PvdCollection, PvdEntry};
