//! Fragments into a bake: the manifest and the glTF scene from what the items wrote, whether
//! one process baked them all or shards did (`lodplan merge`), so both give the same files.

use super::gltf_out::{GltfScene, MeshData, TerrainData};
use super::part::Fragment;
use super::{Manifest, NormalMapBake, ObjectBake, TextureBake, TileBake, Totals, UniformBake};
use crate::lod::{BakeItem, BakeLayout, Plan};
use crate::mesh::area_weighted_normals;
use crate::scene::{Geometry, Scene};
use anyhow::{bail, Result};
use std::collections::BTreeMap;
use std::path::Path;

/// Writes the glTF scene of `fragments` into `dir` and returns the manifest; every item of the
/// bake must be in exactly one fragment.
pub(super) fn assemble(
    scene: &Scene,
    plan: &Plan,
    layout: &BakeLayout,
    fragments: &[Fragment],
    dir: &Path,
) -> Result<Manifest> {
    let mut items = BTreeMap::new();
    for (f, fragment) in fragments.iter().enumerate() {
        for &item in &fragment.items {
            if let Some(other) = items.insert(item, f) {
                bail!("{item:?} was baked twice (fragments {other} and {f})");
            }
        }
    }
    let expected: Vec<BakeItem> = (crate::lod::bake_items(scene, plan, layout).into_iter())
        .map(|(item, _)| item)
        .collect();
    if let Some(missing) = expected.iter().find(|i| !items.contains_key(i)) {
        bail!("{missing:?} was not baked");
    }
    if items.len() != expected.len() {
        bail!("the fragments hold items this bake does not have");
    }
    let mut textures: Vec<Option<(TextureBake, Option<String>)>> = vec![None; scene.textures.len()];
    for t in fragments.iter().flat_map(|f| &f.textures) {
        textures[t.texture] = Some((t.bake.clone(), t.tangent_path.clone()));
    }
    let (textures, tangent_paths): (Vec<TextureBake>, Vec<Option<String>>) = textures
        .into_iter()
        .map(|t| t.expect("every texture baked"))
        .unzip();
    let mut tiles: BTreeMap<(usize, bool), Vec<&super::tile::BakedTile>> = BTreeMap::new();
    for t in fragments.iter().flat_map(|f| &f.tiles) {
        tiles.entry((t.object, t.uniform)).or_default().push(t);
    }
    // Tiles row by row, as `terrain::tiles` lists them.
    tiles
        .values_mut()
        .for_each(|t| t.sort_by_key(|t| (t.tile.cell[1], t.tile.cell[0])));
    let mut gltf = GltfScene::default();
    let mut objects = Vec::new();
    for (index, object) in scene.objects.iter().enumerate() {
        let terrain = match &object.geometry {
            Geometry::Terrain(terrain) => terrain,
            Geometry::Mesh(mesh) => {
                let normals = area_weighted_normals(&mesh.positions, &mesh.triangles);
                gltf.add_mesh(MeshData {
                    name: &object.name,
                    material: object.material,
                    mesh,
                    normals: &normals,
                });
                continue;
            }
        };
        let planned = tiles.remove(&(index, false)).unwrap_or_default();
        let normal_map = object.normal_map.map(|t| NormalMapBake {
            path: textures[t].path.clone(),
            width: textures[t].width,
            height: textures[t].height,
            space: "object".to_string(),
            encoding: "8-bit linear RGB = (n + 1) / 2, +Y up (OpenGL-style)".to_string(),
            tangent_path: tangent_paths[t].clone(),
        });
        let uniform = (layout.uniform_level(scene, plan, index)).map(|level| {
            let tiles: Vec<TileBake> = (tiles.remove(&(index, true)).unwrap_or_default())
                .into_iter()
                .map(|t| t.tile.clone())
                .collect();
            let (vertices, triangles, bytes) = sums(&tiles);
            UniformBake {
                level,
                tiles,
                vertices,
                triangles,
                bytes,
            }
        });
        let mut regions: Vec<_> = planned.iter().flat_map(|t| t.regions.clone()).collect();
        regions.sort_by_key(|r| r.index);
        let planned: Vec<TileBake> = planned.into_iter().map(|t| t.tile.clone()).collect();
        let (vertices, triangles, bytes) = sums(&planned);
        gltf.add_terrain(TerrainData {
            name: &object.name,
            material: object.material,
            tiles: &planned,
            normal_map: normal_map.as_ref(),
        });
        objects.push(ObjectBake {
            name: object.name.clone(),
            tiles: planned,
            vertices,
            triangles,
            bytes,
            mesher: plan.prepass.subdivision.mesher,
            leaves: terrain.leaves,
            regions,
            uniform,
            normal_map,
        });
    }
    gltf.write(scene, &textures, dir)?;
    super::usd_out::write_usd(dir)?;
    let totals = Totals {
        texture_bytes: textures.iter().map(|t| t.bytes).sum(),
        reference_texture_bytes: textures.iter().map(|t| t.reference_bytes).sum(),
        geometry_bytes: objects.iter().map(|o| o.bytes).sum(),
        reference_geometry_bytes: (objects.iter().flat_map(|o| &o.uniform))
            .map(|u| u.bytes)
            .sum(),
        triangles: objects.iter().map(|o| o.triangles).sum(),
        reference_triangles: (objects.iter().flat_map(|o| &o.uniform))
            .map(|u| u.triangles)
            .sum(),
    };
    Ok(Manifest {
        scene: fragments.first().map_or(String::new(), |f| f.scene.clone()),
        plan: "plan.json".to_string(),
        gltf: super::GLTF_FILE.to_string(),
        textures,
        objects,
        tile_leaves: layout.tile_leaves,
        totals,
        bake_ms: fragments.iter().map(|f| f.bake_ms).sum(),
        peak_rss_bytes: fragments
            .iter()
            .map(|f| f.peak_rss_bytes)
            .max()
            .unwrap_or(0),
    })
}

/// Vertices, triangles and bytes over `tiles`.
fn sums(tiles: &[TileBake]) -> (usize, usize, u64) {
    (
        tiles.iter().map(|t| t.vertices).sum(),
        tiles.iter().map(|t| t.triangles).sum(),
        tiles.iter().map(|t| t.bytes).sum(),
    )
}
