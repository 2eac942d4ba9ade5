//! A tile cut from a whole-terrain triangulation (the RTIN's and the greedy TIN's): the
//! triangles whose centroid lies in the tile's regions, and the vertices they use, so that tiles
//! cut from one triangulation meet vertex for vertex.

use super::{Partition, Terrain, TerrainMesh};
use crate::mesh::TriMesh;
use glam::{Vec2, Vec3};
use rayon::prelude::*;

/// The triangles (point ids, wound as terrain meshes are) of `tile` (region indices of
/// `partition`, ascending), region by region and in their given order within one; the vertices
/// in use numbered in id order, at `uv_of(id)` and `position_of(id)`, shaded with
/// [`Terrain::normal`]. Ids need not be dense: a tile of a large grid holds a few of them.
pub(super) fn cut_tile(
    terrain: &Terrain,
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
    let mut used: Vec<usize> = kept.iter().flat_map(|(_, c)| *c).collect();
    used.par_sort_unstable();
    used.dedup();
    let index = |v: usize| used.binary_search(&v).expect("a used point") as u32;
    let uvs: Vec<Vec2> = used.iter().map(|&i| uv_of(i)).collect();
    let normals = uvs.par_iter().map(|&t| terrain.normal(t)).collect();
    TerrainMesh {
        mesh: TriMesh {
            positions: used.iter().map(|&i| position_of(i)).collect(),
            uvs: Some(uvs),
            triangles: kept.iter().map(|&(_, c)| c.map(index)).collect(),
        },
        normals,
        triangle_region: kept.iter().map(|&(r, _)| r).collect(),
    }
}
