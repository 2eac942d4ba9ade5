//! Triangle meshes, the bottom layer: the indexed mesh type, its edge table, vertex normals and
//! the OBJ/PLY files lodplan reads and writes, and the topological checks (what a subdivision
//! scheme cannot take, what "watertight" means). Knows nothing of scenes, plans or subdivision.

mod edges;
mod fans;
mod io;
mod topology;
mod trimesh;
mod validate;

pub use edges::{EdgeTable, NO_FACE};
pub use fans::{corner_fans, first_pinch};
pub use io::{area_weighted_normals, geometry_bytes, write_obj, write_ply};
pub use topology::{topology_report, TopologyReport};
pub use trimesh::TriMesh;
pub use validate::{check_mesh, repair_mesh, MeshDefect, Repaired, Repairs};
