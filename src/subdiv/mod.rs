//! Subdivision: native sqrt(3) (Kobbelt 2000), OpenMesh's sqrt(3) and OpenSubdiv's Loop and
//! Catmull-Clark behind features, one entry point over all of them, and topology checks.

mod edges;
#[cfg(feature = "openmesh")]
mod openmesh;
#[cfg(feature = "opensubdiv")]
mod opensubdiv;
mod scheme;
mod sqrt3;
mod topology;

pub use edges::{EdgeTable, NO_FACE};
pub use scheme::{subdivide, Base, Scheme};
pub use sqrt3::{sqrt3, Smoothing};
pub use topology::{topology_report, TopologyReport};
