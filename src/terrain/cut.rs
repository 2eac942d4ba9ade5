//! A tile cut from a whole-terrain triangulation (the RTIN's and the greedy TIN's): the
//! triangles whose centroid lies in the tile's regions, and the vertices they use, so that tiles
//! cut from one triangulation meet vertex for vertex.

use super::{Partition, Terrain, TerrainMesh};
use crate::mesh::TriMesh;
use glam::{Vec2, Vec3};
use rayon::prelude::*;

/// The triangles (indices of `points` points, wound as terrain meshes are) of `tile` (region
/// indices of `partition`, ascending), region by region and in their given order within one;
/// the vertices in use numbered in point order, at `uv_of(i)` and `position_of(i)`, shaded with
/// [`Terrain::normal`].
pub(super) fn cut_tile(
    terrain: &Terrain,
    points: usize,
    uv_of: impl Fn(usize) -> Vec2 + Sync,
    position_of: impl Fn(usize) -> Vec3,
    triangles: impl IntoIterator<Item = [usize; 3]>,
    partition: &Partition,
    tile: &[u32],
) -> TerrainMesh {
    let region_of_leaf = partition.region_of_leaf();
    let region = |t: Vec2| region_of_leaf[terrain.leaf_of(t) as usize];
    let centroid = |c: [usize; 3]| c.map(&uv_of).into_iter().sum::<Vec2>() / 3.0;
    let mut kept: Vec<(u32, [usize; 3])> = (triangles.into_iter())
        .map(|c| (region(centroid(c)), c))
        .filter(|(r, _)| tile.binary_search(r).is_ok())
        .collect();
    kept.sort_by_key(|&(r, _)| r);
    let mut index = vec![u32::MAX; points];
    for (_, c) in &kept {
        c.iter().for_each(|&v| index[v] = 0);
    }
    let used: Vec<usize> = (0..points).filter(|&i| index[i] == 0).collect();
    for (n, &i) in used.iter().enumerate() {
        index[i] = n as u32;
    }
    let uvs: Vec<Vec2> = used.iter().map(|&i| uv_of(i)).collect();
    let normals = uvs.par_iter().map(|&t| terrain.normal(t)).collect();
    TerrainMesh {
        mesh: TriMesh {
            positions: used.iter().map(|&i| position_of(i)).collect(),
            uvs: Some(uvs),
            triangles: kept.iter().map(|&(_, c)| c.map(|v| index[v])).collect(),
        },
        normals,
        triangle_region: kept.iter().map(|&(r, _)| r).collect(),
    }
}
