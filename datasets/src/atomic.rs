//! Atomic file writes: a reader sees the old file or the complete new one, never a
//! partial write. The one implementation is the scenes crate's, which every crate
//! downstream shares.

pub use ambient_scenes::io::write_atomic;
