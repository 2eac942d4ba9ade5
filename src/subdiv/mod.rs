//! Subdivision: native sqrt(3) (Kobbelt 2000) and mesh topology checks.

mod edges;
mod sqrt3;
mod topology;

pub use edges::{EdgeTable, NO_FACE};
pub use sqrt3::{sqrt3, Smoothing};
pub use topology::{topology_report, TopologyReport};
