//! Topological checks of a triangle mesh: what "watertight" means, counted.

use super::EdgeTable;
use serde::{Deserialize, Serialize};

/// Topological counts of a triangle mesh.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct TopologyReport {
    /// Vertices.
    pub vertices: usize,
    /// Triangles.
    pub triangles: usize,
    /// Undirected edges.
    pub edges: usize,
    /// Edges with one face.
    pub boundary_edges: usize,
    /// Vertices that no triangle uses.
    pub isolated_vertices: usize,
}

/// Counts edges by kind; `Err` carries the first non-manifold or inconsistently wound edge.
pub fn topology_report(
    vertex_count: usize,
    triangles: &[[u32; 3]],
) -> anyhow::Result<TopologyReport> {
    let edges = EdgeTable::new(triangles)?;
    let boundary_edges = (0..edges.ends.len() as u32)
        .filter(|&e| edges.is_boundary(e))
        .count();
    let mut used = vec![false; vertex_count];
    for t in triangles {
        for &v in t {
            used[v as usize] = true;
        }
    }
    Ok(TopologyReport {
        vertices: vertex_count,
        triangles: triangles.len(),
        edges: edges.ends.len(),
        boundary_edges,
        isolated_vertices: used.iter().filter(|u| !**u).count(),
    })
}
