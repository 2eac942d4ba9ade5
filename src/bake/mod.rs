//! Baking a plan: every terrain's planned mesh and its uniform reference as OBJ and PLY, every
//! texture at its planned size, and the [`Manifest`] that lists them. The command (`lodplan
//! bake`) adds the staging directory, the plan file and the summary it prints.

mod gltf_out;
mod manifest;

pub use gltf_out::GLTF_FILE;

pub use manifest::{
    Manifest, NormalMapBake, ObjectBake, RegionBake, TextureBake, Totals, UniformBake,
};

use crate::lod::{Plan, RegionPlan};
use crate::mesh::{area_weighted_normals, geometry_bytes, topology_report, write_obj, write_ply};
use crate::scene::{Geometry, Scene, TextureSource};
use crate::subdiv::Scheme;
use crate::terrain::{build_terrain_mesh, estimate_triangles, Terrain, TerrainMesh};
use crate::texture::{bake_textures, NormalSpace, TexelSource, TextureRequest, TextureUsage};
use anyhow::{bail, Context, Result};
use gltf_out::{GltfScene, MeshData};
use std::io::BufWriter;
use std::path::Path;
use std::time::Instant;

/// What a bake may do beyond following the plan.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BakeSettings {
    /// The uniform reference written beside the plan.
    pub uniform: UniformReference,
    /// Refuse a bake whose estimated geometry exceeds this many GB (10^9 bytes).
    pub max_memory_gb: f64,
    /// Write 0 for every time, so that the same plan gives the same manifest.
    pub reproducible: bool,
    /// The texture file format; `None`: resized images keep their format's family, the rest
    /// is PNG.
    pub texture_format: Option<crate::texture::TextureFormat>,
}

/// Which uniform reference a bake writes beside the planned meshes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum UniformReference {
    /// The plan's finest level on the leaf grid (what one would bake without a plan).
    Finest,
    /// This level on the leaf grid.
    Level(u32),
    /// None: a large terrain's uniform reference can dwarf its plan (the demo's at 1920 x 1080
    /// is 24x its triangles), and a bake for rendering does not need it.
    Skip,
}

/// The requests that bake every texture of `scene` at `sizes` (scene order, one per texture).
pub fn texture_requests<'a>(scene: &'a Scene, sizes: &[[u32; 2]]) -> Vec<TextureRequest<'a>> {
    assert_eq!(sizes.len(), scene.textures.len(), "one size per texture");
    scene
        .textures
        .iter()
        .zip(sizes)
        .map(|(texture, &[width, height])| TextureRequest {
            name: &texture.name,
            usage: texture.usage,
            source: match &texture.source {
                TextureSource::Procedural { function, .. } => TexelSource::Procedural(function),
                TextureSource::Image { origin, .. } => TexelSource::Image(origin),
                TextureSource::TerrainNormal { object, .. } => {
                    let Geometry::Terrain(terrain) = &scene.objects[*object].geometry else {
                        unreachable!("terrain normal maps belong to terrains (scene::load)");
                    };
                    TexelSource::TerrainNormal(terrain, NormalSpace::World)
                }
            },
            width,
            height,
        })
        .collect()
}

/// Writes every terrain mesh (planned and uniform) and every texture of `plan` into `dir` and
/// returns the manifest (not written: the caller decides where). `on_texel_row` is called per
/// synthesized texel row ([`Plan::procedural_texel_rows`] in all).
pub fn bake(
    scene: &Scene,
    plan: &Plan,
    dir: &Path,
    settings: &BakeSettings,
    on_texel_row: &(dyn Fn() + Sync),
) -> Result<Manifest> {
    let start = Instant::now();
    let mut objects = Vec::new();
    let mut normal_maps = Vec::new();
    let mut gltf = GltfScene::default();
    // Terrain meshes are added with their normal map's path once the textures are baked.
    let mut terrain_meshes = Vec::new();
    for (index, object) in scene.objects.iter().enumerate() {
        let terrain = match &object.geometry {
            Geometry::Terrain(terrain) => terrain,
            Geometry::Mesh(mesh) => {
                let normals = area_weighted_normals(&mesh.positions, &mesh.triangles);
                gltf.add_mesh(MeshData {
                    name: &object.name,
                    material: object.material,
                    positions: &mesh.positions,
                    normals: &normals,
                    tangents: None,
                    uvs: mesh.uvs.as_deref(),
                    triangles: &mesh.triangles,
                    normal_map: None,
                });
                continue;
            }
        };
        let object_plan = &plan.objects[index];
        let levels = object_plan.levels();
        let partition = object_plan
            .partition()
            .context("the plan of a terrain has no leaf grid")?;
        let scheme = scene.plan.subdivision.scheme;
        let uniform_level = match settings.uniform {
            UniformReference::Finest => Some(object_plan.finest_uniform_level(scheme)),
            UniformReference::Level(level) => Some(level),
            UniformReference::Skip => None,
        };
        let uniform_grid = terrain.leaf_grid();
        let uniform_levels = uniform_level.map(|l| (l, vec![l; uniform_grid.regions.len()]));
        check_memory(terrain, &levels, scheme, settings.max_memory_gb)
            .with_context(|| format!("planned bake of terrain {:?}", object.name))?;
        if let Some((_, levels)) = &uniform_levels {
            check_memory(terrain, levels, scheme, settings.max_memory_gb)
                .with_context(|| format!("uniform bake of terrain {:?}", object.name))?;
        }
        let planned = build_terrain_mesh(terrain, &partition, &levels, scheme)?;
        let name = &object.name;
        let files = |suffix: &str| (format!("{name}{suffix}.obj"), format!("{name}{suffix}.ply"));
        let (obj, ply) = files("");
        write_mesh(dir, &obj, &ply, &planned)?;
        let uniform = (uniform_levels.map(|(level, levels)| -> Result<UniformBake> {
            let reference = build_terrain_mesh(terrain, &uniform_grid, &levels, scheme)?;
            let (uobj, uply) = files(".uniform");
            write_mesh(dir, &uobj, &uply, &reference)?;
            let (vertices, triangles) = (
                reference.mesh.positions.len(),
                reference.mesh.triangles.len(),
            );
            Ok(UniformBake {
                level,
                obj: uobj,
                ply: uply,
                vertices,
                triangles,
                bytes: geometry_bytes(vertices, triangles),
            })
        }))
        .transpose()?;
        objects.push(ObjectBake {
            name: name.clone(),
            obj,
            ply,
            vertices: planned.mesh.positions.len(),
            triangles: planned.mesh.triangles.len(),
            bytes: geometry_bytes(planned.mesh.positions.len(), planned.mesh.triangles.len()),
            topology: topology_report(planned.mesh.positions.len(), &planned.mesh.triangles)?,
            leaves: partition.leaves,
            regions: region_rows(&planned, &object_plan.regions),
            uniform,
            normal_map: None,
        });
        normal_maps.push(object.normal_map);
        terrain_meshes.push((index, planned));
    }
    let sizes: Vec<[u32; 2]> = plan.textures.iter().map(|t| [t.width, t.height]).collect();
    let mut requests = texture_requests(scene, &sizes);
    // Each terrain normal map once more in its terrain's tangent frame: glTF's normalTexture.
    let tangent_names: Vec<String> = (normal_maps.iter().flatten())
        .map(|&t| format!("{}.tangent", scene.textures[t].name))
        .collect();
    for (&t, name) in normal_maps.iter().flatten().zip(&tangent_names) {
        let world = requests[t];
        let TexelSource::TerrainNormal(terrain, _) = world.source else {
            unreachable!("a terrain's normal map is a terrain normal texture (scene::load)");
        };
        requests.push(TextureRequest {
            name,
            usage: TextureUsage::Normal,
            source: TexelSource::TerrainNormal(terrain, NormalSpace::Tangent),
            ..world
        });
    }
    let mut baked = bake_textures(&requests, dir, settings.texture_format, on_texel_row)?;
    let mut tangent_maps = baked.split_off(scene.textures.len()).into_iter();
    let mut textures: Vec<TextureBake> = (baked.into_iter().zip(&plan.textures))
        .map(|(baked, planned)| TextureBake::new(baked, planned.reference_bytes))
        .collect();
    for (object, texture) in objects.iter_mut().zip(normal_maps) {
        object.normal_map = texture.map(|t| NormalMapBake {
            path: textures[t].path.clone(),
            width: textures[t].width,
            height: textures[t].height,
            space: "object".to_string(),
            encoding: "8-bit linear RGB = (n + 1) / 2, +Y up (OpenGL-style)".to_string(),
            tangent_path: tangent_maps.next().expect("one per normal map").path,
        });
    }
    for ((index, mesh), bake) in terrain_meshes.iter().zip(&objects) {
        let object = &scene.objects[*index];
        let Geometry::Terrain(terrain) = &object.geometry else {
            unreachable!("terrain_meshes holds terrains");
        };
        // With a normal map, the mesh carries the frame the tangent-space map is in.
        let frame = terrain.tangent_frame();
        let count = mesh.mesh.positions.len();
        let (normals, tangents) = match &bake.normal_map {
            Some(_) => (
                vec![frame.normal; count],
                Some(vec![frame.tangent.extend(frame.handedness); count]),
            ),
            None => (mesh.normals.clone(), None),
        };
        gltf.add_mesh(MeshData {
            name: &object.name,
            material: object.material,
            positions: &mesh.mesh.positions,
            normals: &normals,
            tangents: tangents.as_deref(),
            uvs: mesh.mesh.uvs.as_deref(),
            triangles: &mesh.mesh.triangles,
            normal_map: bake.normal_map.as_ref(),
        });
    }
    drop(terrain_meshes);
    gltf.write(scene, &textures, dir)?;
    if settings.reproducible {
        textures.iter_mut().for_each(|t| t.millis = 0.0);
    }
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
    let (bake_ms, peak_rss_bytes) = if settings.reproducible {
        (0.0, 0)
    } else {
        (start.elapsed().as_secs_f64() * 1e3, peak_rss_bytes())
    };
    Ok(Manifest {
        scene: scene.path.display().to_string(),
        plan: "plan.json".to_string(),
        gltf: GLTF_FILE.to_string(),
        textures,
        objects,
        totals,
        bake_ms,
        peak_rss_bytes,
    })
}

/// The process's peak resident set so far (`VmHWM` in `/proc/self/status`), 0 where there is
/// no such file.
fn peak_rss_bytes() -> u64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    (status.lines())
        .find_map(|line| line.strip_prefix("VmHWM:"))
        .and_then(|rest| rest.trim().strip_suffix("kB"))
        .and_then(|kb| kb.trim().parse::<u64>().ok())
        .map_or(0, |kb| kb * 1024)
}

/// Refuses a bake whose geometry estimate passes the limit, before allocating any of it.
fn check_memory(terrain: &Terrain, levels: &[u32], scheme: Scheme, max_gb: f64) -> Result<()> {
    let triangles = estimate_triangles(terrain, levels, scheme);
    // Vertices are about half the triangles; subdivision holds two generations at once.
    let bytes = 2.0 * geometry_bytes((triangles / 2) as usize, triangles as usize) as f64;
    if bytes > max_gb * 1e9 {
        bail!(
            "it would make about {triangles} triangles and need about {:.1} GB; pass --max-memory-gb {:.0} (or more) to allow it",
            bytes / 1e9,
            (bytes / 1e9).ceil()
        );
    }
    Ok(())
}

fn region_rows(mesh: &TerrainMesh, regions: &[RegionPlan]) -> Vec<RegionBake> {
    let mut triangles = vec![0usize; regions.len()];
    let mut seen = vec![u32::MAX; mesh.mesh.positions.len()];
    let mut vertices = vec![0usize; regions.len()];
    // Triangles come region by region, so "last region that counted this vertex" suffices.
    for (t, &r) in mesh.mesh.triangles.iter().zip(&mesh.triangle_region) {
        triangles[r as usize] += 1;
        for &v in t {
            if seen[v as usize] != r {
                seen[v as usize] = r;
                vertices[r as usize] += 1;
            }
        }
    }
    regions
        .iter()
        .enumerate()
        .map(|(r, plan)| RegionBake {
            index: r as u32,
            level: plan.level,
            uv_rect: plan.uv_rect,
            vertices: vertices[r],
            triangles: triangles[r],
            bytes: geometry_bytes(vertices[r], triangles[r]),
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
