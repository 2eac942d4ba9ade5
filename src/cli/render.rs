//! `lodplan render`: the evaluation renderer on a scene plus a `lodplan bake` directory.

use crate::atomic_file::write_atomically;
use crate::eval::{MipTexture, Renderer};
use crate::scene::SceneGeometry;
use crate::scene::{load_scene, Geometry, Resolution, TriMesh};
use crate::terrain::TerrainMesh;
use anyhow::{bail, Context, Result};
use serde_json::Value;
use std::path::Path;

/// Renders `scene` from its first camera with the textures and terrain meshes of the bake in
/// `bake` (as its `manifest.json` lists them) and writes a PNG to `output`.
pub fn run_render(
    scene_path: &Path,
    bake: &Path,
    render: Option<Resolution>,
    output: &Path,
) -> Result<()> {
    let mut scene = load_scene(scene_path)?;
    if let Some(r) = render {
        scene.render = r;
    }
    let manifest_path = bake.join("manifest.json");
    let text = std::fs::read_to_string(&manifest_path)
        .with_context(|| format!("cannot read {}", manifest_path.display()))?;
    let manifest: Value = serde_json::from_str(&text)
        .with_context(|| format!("{} is not valid JSON", manifest_path.display()))?;
    let entry = |list: &str, name: &str, field: &str| -> Result<String> {
        manifest[list]
            .as_array()
            .and_then(|items| items.iter().find(|i| i["name"] == name))
            .and_then(|i| i[field].as_str())
            .map(str::to_string)
            .with_context(|| format!("{} lists no {list} entry {name:?}", manifest_path.display()))
    };
    let textures = scene
        .textures
        .iter()
        .map(|t| MipTexture::load(&bake.join(entry("textures", &t.name, "path")?), t.usage))
        .collect::<Result<Vec<_>>>()?;
    let meshes = scene
        .objects
        .iter()
        .map(|o| match &o.geometry {
            Geometry::Terrain(terrain) => {
                let path = bake.join(entry("objects", &o.name, "obj")?);
                let mesh = TriMesh::load_obj(&path)?;
                let Some(uvs) = &mesh.uvs else {
                    bail!("{} has no UVs: not a lodplan terrain bake", path.display());
                };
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
    let image = Renderer::new(&scene, &geometry, &textures).render(camera, scene.render);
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
