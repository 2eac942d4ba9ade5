//! `lodplan render`: the evaluation renderer on a scene plus a `lodplan bake` directory.

use crate::atomic_file::write_atomically;
use crate::bake::Manifest;
use crate::eval::{MipTexture, Renderer};
use crate::mesh::TriMesh;
use crate::scene::{load_scene, Geometry, Resolution};
use crate::terrain::TerrainMesh;
use crate::trace::SceneGeometry;
use anyhow::{bail, Context, Result};
use std::path::Path;

/// Renders `scene` from its first camera with the textures and terrain meshes of the bake in
/// `bake` (as its `manifest.json` lists them), sampled as `referee` says, and writes a PNG to
/// `output`.
pub fn run_render(
    scene_path: &Path,
    bake: &Path,
    render: Option<Resolution>,
    referee: &super::referee::RefereeOptions,
    output: &Path,
) -> Result<()> {
    let mut scene = load_scene(scene_path)?;
    if let Some(r) = render {
        scene.render = r;
    }
    let sampling = referee.sampling(&scene, "lodplan render")?;
    let manifest = Manifest::load(bake)?;
    let missing = |list: &str, name: &str| {
        anyhow::anyhow!(
            "{} lists no {list} entry {name:?}",
            bake.join("manifest.json").display()
        )
    };
    let textures = scene
        .textures
        .iter()
        .map(|t| {
            let entry = (manifest.textures.iter().find(|e| e.name == t.name))
                .ok_or_else(|| missing("textures", &t.name))?;
            MipTexture::load(&bake.join(&entry.path), t.usage)
        })
        .collect::<Result<Vec<_>>>()?;
    let meshes = scene
        .objects
        .iter()
        .map(|o| match &o.geometry {
            Geometry::Terrain(terrain) => {
                let entry = (manifest.objects.iter().find(|e| e.name == o.name))
                    .ok_or_else(|| missing("objects", &o.name))?;
                // The tiles side by side: their border vertices are bit-identical, so the
                // tracer's watertight test sees no seam.
                let mut mesh = TriMesh::default();
                let mut uvs = Vec::new();
                for tile in &entry.tiles {
                    let path = bake.join(&tile.obj);
                    let part = TriMesh::load_obj(&path)?;
                    let Some(part_uvs) = part.uvs else {
                        bail!("{} has no UVs: not a lodplan terrain bake", path.display());
                    };
                    let offset = mesh.positions.len() as u32;
                    mesh.triangles
                        .extend(part.triangles.iter().map(|t| t.map(|v| v + offset)));
                    mesh.positions.extend(part.positions);
                    uvs.extend(part_uvs);
                }
                mesh.uvs = Some(uvs);
                let uvs = mesh.uvs.as_ref().expect("set above");
                // The height field's normals, as the bake wrote them.
                let normals = uvs.iter().map(|&uv| terrain.normal(uv)).collect();
                Ok(Some(TerrainMesh {
                    triangle_region: vec![0; mesh.triangles.len()],
                    mesh,
                    normals,
                }))
            }
            Geometry::Mesh(_) => Ok(None),
        })
        .collect::<Result<Vec<_>>>()?;
    let refs: Vec<Option<&TerrainMesh>> = meshes.iter().map(Option::as_ref).collect();
    let geometry = SceneGeometry::build(&scene, &refs)?;
    let camera = scene.cameras.first().context("the scene has no camera")?;
    let image = Renderer::new(&scene, &geometry, &textures).render(camera, scene.render, sampling);
    let mut png = Vec::new();
    image
        .write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
        .context("cannot encode PNG")?;
    write_atomically(output, &png)?;
    println!(
        "rendered {}x{} ({} triangles) to {}",
        scene.render.width,
        scene.render.height,
        geometry.triangle_count(),
        output.display()
    );
    Ok(())
}
