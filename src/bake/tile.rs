//! Baking one terrain tile: built with its neighbours' borders only, written as OBJ, PLY and
//! (for the plan's mesh) its glTF buffer, then dropped, so a bake holds one tile at a time.

use super::gltf_out::write_tile_buffer;
use super::{BakeSettings, RegionBake, TileBake, TileNormalMap};
use crate::lod::Plan;
use crate::mesh::{geometry_bytes, topology_report, write_obj, write_ply, TriMesh};
use crate::scene::{Geometry, Scene, TerrainMesher};
use crate::terrain::{
    tiles, vertex_tangents, MeshFrame, Meshing, Terrain, TerrainMesh, TexelWindow,
};
use crate::texture::{bake_textures, NormalSpace, TexelSource, TextureRequest, TextureUsage};
use anyhow::{bail, Context, Result};
use glam::Vec3;
use std::borrow::Cow;
use std::io::BufWriter;
use std::path::Path;

/// A baked tile, as a shard's fragment lists it.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BakedTile {
    /// The terrain's index in the scene's objects.
    pub object: usize,
    /// The uniform reference's tile rather than the plan's.
    pub uniform: bool,
    /// Its files and counts.
    pub tile: TileBake,
    /// Per region it holds (planned tiles only), what the manifest lists.
    pub regions: Vec<RegionBake>,
}

/// Builds and writes the tile at `cell` of terrain `object` (the plan's mesh, or the uniform
/// reference's) into `dir`; refuses one whose estimate passes `settings.max_memory_gb`.
pub(super) fn bake_tile(
    scene: &Scene,
    plan: &Plan,
    settings: &BakeSettings,
    (object, cell, uniform): (usize, [u32; 2], bool),
    dir: &Path,
) -> Result<BakedTile> {
    let layout = &settings.layout;
    let o = &scene.objects[object];
    let Geometry::Terrain(terrain) = &o.geometry else {
        bail!("object {:?} is not a terrain: it has no tiles", o.name);
    };
    let object_plan = &plan.objects[object];
    let (partition, meshing) = if uniform {
        let level = (layout.uniform_level(scene, plan, object))
            .context("the bake has no uniform reference")?;
        let grid = terrain.leaf_grid();
        let levels = vec![level; grid.regions.len()];
        let scheme = scene.plan.subdivision.scheme;
        (grid, Meshing::Levels { scheme, levels })
    } else {
        let partition =
            (object_plan.partition()).context("the plan of a terrain has no leaf grid")?;
        (partition, plan.meshing(object, terrain))
    };
    let tile = (tiles(&partition, layout.tile_leaves).into_iter())
        .find(|t| t.cell == cell)
        .with_context(|| format!("terrain {:?} has no tile {cell:?}", o.name))?;
    let what = if uniform { "uniform" } else { "planned" };
    let mesh_frame = o.mesh_frame_normal_map();
    let (triangles, mesh_bytes) = meshing.estimate(terrain, &tile.regions);
    // A mesh-frame map locates every texel of the tile's window on the mesh first; the window
    // is the tile's share of the map and a little more, counted here as the tiles' share.
    let locator_bytes = mesh_frame.map_or(0, |t| {
        let texels = u64::from(plan.textures[t].width) * u64::from(plan.textures[t].height);
        let leaves = u64::from(partition.leaves[0]) * u64::from(partition.leaves[1]);
        let tile_leaves: u64 = (tile.regions.iter())
            .map(|&r| {
                let [w, h] = partition.regions[r as usize].size().map(u64::from);
                w * h
            })
            .sum();
        texels * tile_leaves.max(1) / leaves.max(1) * MeshFrame::BYTES_PER_TEXEL
    });
    check_memory(
        (triangles, mesh_bytes + locator_bytes),
        settings.max_memory_gb,
    )
    .with_context(|| format!("{what} bake of terrain {:?}, tile {cell:?}", o.name))?;
    let mesh = meshing.build_tile(terrain, &partition, &tile.regions)?;
    // No dots in the object's part: the suffixes' dots then cannot make two files one.
    let stem = format!(
        "{}{}{}",
        crate::file_name::stem(&o.name, false),
        if uniform { ".uniform" } else { "" },
        layout
            .tile_leaves
            .map_or(String::new(), |_| format!(".tile-{}-{}", cell[0], cell[1]))
    );
    let (obj, ply) = (format!("{stem}.obj"), format!("{stem}.ply"));
    write_mesh(dir, &obj, &ply, &mesh)?;
    // An empty tile (no triangle's centroid in it: a TIN's triangles may span tiles) has no
    // buffer, as glTF refuses empty accessors.
    let mut normal_map = None;
    let bin = (!uniform && !mesh.mesh.triangles.is_empty())
        .then(|| -> Result<String> {
            let bin = format!("{stem}.bin");
            // With a normal map, the mesh carries the frame the tangent-space map is in.
            let count = mesh.mesh.positions.len();
            let (normals, tangents): (Cow<[Vec3]>, _) = match (o.normal_map, mesh_frame) {
                (Some(_), Some(texture)) => {
                    // The height field's normals, not the triangles' own: the frame then turns
                    // less between neighbouring texels, and the map read in it is nearer the
                    // surface's normal (Cycles' normal pass on the ground fixture's plan, against
                    // the object-space map: 2.4 degrees off at the 90th percentile, 3.2 with
                    // area-weighted normals).
                    let tangents = vertex_tangents(&mesh.mesh, &mesh.normals);
                    normal_map = Some(bake_mesh_frame_map(
                        (scene, plan, texture),
                        terrain,
                        (&mesh.mesh, &mesh.normals, &tangents),
                        (dir, &stem),
                        settings,
                    )?);
                    (Cow::Borrowed(&mesh.normals), Some(tangents))
                }
                (Some(_), None) => {
                    let frame = terrain.tangent_frame();
                    let tangent = frame.tangent.extend(frame.handedness);
                    (
                        Cow::Owned(vec![frame.normal; count]),
                        Some(vec![tangent; count]),
                    )
                }
                (None, _) => (Cow::Borrowed(&mesh.normals), None),
            };
            write_tile_buffer(&dir.join(&bin), &mesh.mesh, &normals, tangents.as_deref())?;
            Ok(bin)
        })
        .transpose()?;
    let (vertices, triangles) = (mesh.mesh.positions.len(), mesh.mesh.triangles.len());
    let bounds = (mesh.mesh.positions.iter()).fold(
        [Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)],
        |[lo, hi], &p| [lo.min(p), hi.max(p)],
    );
    let regions = if uniform {
        Vec::new()
    } else {
        region_rows(&mesh, &tile.regions, plan, object)
    };
    Ok(BakedTile {
        object,
        uniform,
        tile: TileBake {
            cell,
            obj,
            ply,
            bin,
            vertices,
            triangles,
            bytes: geometry_bytes(vertices, triangles),
            topology: topology_report(vertices, &mesh.mesh.triangles)?,
            bounds: bounds.map(|corner| corner.to_array()),
            regions: tile.regions,
            normal_map,
        },
        regions,
    })
}

/// Bakes normal-map `texture` of `terrain` at its planned size against `mesh`'s own frame, the
/// window of it the mesh reads, as `textures/<texture>.tangent.png` (where the flat frame's map
/// would be) in a bake without tiles, `textures/<tile's stem>.tangent.png` in one with.
fn bake_mesh_frame_map(
    (scene, plan, texture): (&Scene, &Plan, usize),
    terrain: &Terrain,
    (mesh, normals, tangents): (&TriMesh, &[Vec3], &[glam::Vec4]),
    (dir, stem): (&Path, &str),
    settings: &BakeSettings,
) -> Result<TileNormalMap> {
    let size = [plan.textures[texture].width, plan.textures[texture].height];
    let uvs = mesh.uvs.as_deref().expect("terrain meshes carry UVs");
    let window = TexelWindow::around(size, uvs);
    let frame = MeshFrame::new(mesh, normals, tangents, window);
    // By the tile, not by its window: two tiles of a coarse TIN may both read the whole map.
    let name = match settings.layout.tile_leaves {
        None => format!("{}.tangent", scene.textures[texture].name),
        Some(_) => format!("{stem}.tangent"),
    };
    let request = TextureRequest {
        name: &name,
        usage: TextureUsage::Normal,
        source: TexelSource::TerrainNormal(terrain, NormalSpace::Mesh(&frame)),
        width: window.size[0],
        height: window.size[1],
    };
    let baked = bake_textures(
        &[request],
        dir,
        settings.texture_format,
        settings.max_memory_bytes(),
        &|| {},
    )?;
    let baked = baked.into_iter().next().expect("one request, one texture");
    Ok(TileNormalMap {
        path: baked.path,
        window,
    })
}

/// Refuses a tile whose estimate ([`Meshing::estimate`]) passes the limit, before allocating
/// any of it.
fn check_memory((triangles, bytes): (u64, u64), max_gb: f64) -> Result<()> {
    let bytes = bytes as f64;
    if bytes > max_gb * 1e9 {
        bail!(
            "it would make up to {triangles} triangles and need about {:.1} GB; pass --max-memory-gb {:.0} (or more), or bake in smaller tiles (--tile-leaves)",
            bytes / 1e9,
            (bytes / 1e9).ceil()
        );
    }
    Ok(())
}

/// Per region of the tile (`regions`, indices into terrain `object`'s regions in `plan`), its
/// level, tolerance, rectangle and what the tile's mesh holds of it.
fn region_rows(mesh: &TerrainMesh, regions: &[u32], plan: &Plan, object: usize) -> Vec<RegionBake> {
    let settings = &plan.prepass.subdivision;
    (regions.iter().zip(mesh.region_counts(regions)))
        .map(|(&r, (vertices, triangles))| {
            let region = &plan.objects[object].regions[r as usize];
            RegionBake {
                index: r,
                level: region.level,
                tolerance: match settings.mesher {
                    TerrainMesher::Rtin => Some(region.tolerance(settings)),
                    TerrainMesher::Tin => {
                        settings.tin_tolerance.or(Some(region.tolerance(settings)))
                    }
                    TerrainMesher::Regions | TerrainMesher::TexelGrid => None,
                }
                .filter(|t| t.is_finite()),
                uv_rect: region.uv_rect,
                vertices,
                triangles,
                bytes: geometry_bytes(vertices, triangles),
            }
        })
        .collect()
}

fn write_mesh(dir: &Path, obj: &str, ply: &str, mesh: &TerrainMesh) -> Result<()> {
    for (name, ply_format) in [(obj, false), (ply, true)] {
        let path = dir.join(name);
        let file = std::fs::File::create(&path)
            .with_context(|| format!("cannot create {}", path.display()))?;
        let mut out = BufWriter::new(file);
        if ply_format {
            write_ply(&mut out, &mesh.mesh, &mesh.normals)
        } else {
            write_obj(&mut out, &mesh.mesh, &mesh.normals)
        }
        .and_then(|_| std::io::Write::flush(&mut out))
        .with_context(|| format!("cannot write {}", path.display()))?;
    }
    Ok(())
}
