//! `lodplan bake`: plan, then write the planned terrain meshes (and their uniform reference).

use super::plan::PlanOptions;
use super::{megabytes, write_json};
use crate::atomic_file::StagedDir;
use crate::lod::{plan_loaded, PlanRun, RegionPlan};
use crate::meshio::{geometry_bytes, write_obj, write_ply};
use crate::prepass::Backend;
use crate::scene::{load_scene, Geometry};
use crate::subdiv::{topology_report, Scheme, TopologyReport};
use crate::terrain::{build_terrain_mesh, estimate_triangles, Terrain, TerrainMesh};
use crate::texture::{bake_textures, TextureBake};
use anyhow::{bail, Context, Result};
use serde::Serialize;
use std::io::BufWriter;
use std::path::Path;
use std::time::Instant;

#[derive(Debug, Clone, clap::Args)]
pub struct BakeOptions {
    /// Output directory (meshes, manifest.json, plan.json).
    #[arg(long)]
    pub out: std::path::PathBuf,
    /// Level of the uniform reference bake (default: the largest planned level).
    #[arg(long)]
    pub uniform: Option<u32>,
    /// Replace an existing output directory.
    #[arg(long)]
    pub force: bool,
    /// Print one row per texture.
    #[arg(long)]
    pub verbose: bool,
    /// Refuse bakes whose estimated geometry exceeds this many GB (10^9 bytes).
    #[arg(long, default_value_t = 8.0)]
    pub max_memory_gb: f64,
    #[command(flatten)]
    pub plan: PlanOptions,
}

#[derive(Debug, Serialize)]
pub struct Manifest {
    pub scene: String,
    pub plan: String,
    pub textures: Vec<TextureBake>,
    pub objects: Vec<ObjectBake>,
    pub totals: Totals,
    pub bake_ms: f64,
}

#[derive(Debug, Serialize)]
pub struct ObjectBake {
    pub name: String,
    pub obj: String,
    pub ply: String,
    pub vertices: usize,
    pub triangles: usize,
    pub bytes: u64,
    pub topology: TopologyReport,
    /// The leaf grid the regions' rectangles count in.
    pub leaves: [u32; 2],
    pub regions: Vec<RegionBake>,
    pub uniform: UniformBake,
    /// The terrain's normal map, for both meshes (`null` with `"normal_map": false`).
    pub normal_map: Option<NormalMapBake>,
}

/// How a renderer wires a terrain normal map.
#[derive(Debug, Serialize)]
pub struct NormalMapBake {
    /// The texture's file, relative to the bake directory (also listed under `textures`).
    pub path: String,
    pub width: u32,
    pub height: u32,
    /// Always `"object"`: normals in the OBJ/PLY's own coordinates (lodplan's world, y up), not
    /// tangent space, so the map does not depend on the mesh it is applied to.
    pub space: &'static str,
    /// How a texel encodes a unit normal `n`.
    pub encoding: &'static str,
}

#[derive(Debug, Serialize)]
pub struct RegionBake {
    pub index: u32,
    pub level: u32,
    /// The region's (u, v) rectangle `[u0, v0, u1, v1]`.
    pub uv_rect: [f32; 4],
    /// Vertices of this region's triangles; border vertices count in every region they touch.
    pub vertices: usize,
    pub triangles: usize,
    pub bytes: u64,
}

#[derive(Debug, Serialize)]
pub struct UniformBake {
    pub level: u32,
    pub obj: String,
    pub ply: String,
    pub vertices: usize,
    pub triangles: usize,
    pub bytes: u64,
}

#[derive(Debug, Serialize)]
pub struct Totals {
    pub texture_bytes: u64,
    pub reference_texture_bytes: u64,
    pub geometry_bytes: u64,
    pub reference_geometry_bytes: u64,
    pub triangles: usize,
    pub reference_triangles: usize,
}

pub(super) fn run_bake(scene_path: &Path, options: &BakeOptions) -> Result<()> {
    let out = StagedDir::new(&options.out, options.force)?;
    let mut scene = load_scene(scene_path)?;
    options.plan.apply(&mut scene)?;
    let (backend, fallback, device_ms) = Backend::open(options.plan.backend)?;
    let run = PlanRun {
        fallback_reason: fallback,
        device_ms,
        reproducible: options.plan.reproducible,
        per_view: options.plan.per_view,
    };
    let plan = plan_loaded(&scene, &backend, &run)?;
    let start = Instant::now();
    let mut objects = Vec::new();
    let mut normal_maps = Vec::new();
    for (index, object) in scene.objects.iter().enumerate() {
        let Geometry::Terrain(terrain) = &object.geometry else {
            continue;
        };
        let object_plan = &plan.objects[index];
        let levels = object_plan.levels();
        let partition = object_plan
            .partition()
            .context("the plan of a terrain has no leaf grid")?;
        let scheme = scene.plan.subdivision.scheme;
        let uniform = options
            .uniform
            .unwrap_or_else(|| object_plan.finest_uniform_level(scheme));
        let uniform_grid = terrain.leaf_grid();
        let uniform_levels = vec![uniform; uniform_grid.regions.len()];
        for (what, levels) in [("planned", &levels), ("uniform", &uniform_levels)] {
            check_memory(
                terrain,
                levels,
                scene.plan.subdivision.scheme,
                options.max_memory_gb,
            )
            .with_context(|| format!("{what} bake of terrain {:?}", object.name))?;
        }
        let planned = build_terrain_mesh(terrain, &partition, &levels, scheme)?;
        let reference = build_terrain_mesh(terrain, &uniform_grid, &uniform_levels, scheme)?;
        let name = &object.name;
        let files = |suffix: &str| (format!("{name}{suffix}.obj"), format!("{name}{suffix}.ply"));
        let (obj, ply) = files("");
        write_mesh(out.path(), &obj, &ply, &planned)?;
        let (uobj, uply) = files(".uniform");
        write_mesh(out.path(), &uobj, &uply, &reference)?;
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
            uniform: UniformBake {
                level: uniform,
                obj: uobj,
                ply: uply,
                vertices: reference.mesh.positions.len(),
                triangles: reference.mesh.triangles.len(),
                bytes: geometry_bytes(
                    reference.mesh.positions.len(),
                    reference.mesh.triangles.len(),
                ),
            },
            normal_map: None,
        });
        normal_maps.push(object.normal_map);
    }
    let bar = indicatif::ProgressBar::new(plan.procedural_texel_rows())
        .with_message("synthesizing textures");
    let mut textures = bake_textures(&scene, &plan, out.path(), &|| bar.inc(1))?;
    bar.finish_and_clear();
    for (object, texture) in objects.iter_mut().zip(normal_maps) {
        object.normal_map = texture.map(|t| NormalMapBake {
            path: textures[t].path.clone(),
            width: textures[t].width,
            height: textures[t].height,
            space: "object",
            encoding: "8-bit linear RGB = (n + 1) / 2, +Y up (OpenGL-style)",
        });
    }
    if options.plan.reproducible {
        textures.iter_mut().for_each(|t| t.millis = 0.0);
    }
    let totals = Totals {
        texture_bytes: textures.iter().map(|t| t.bytes).sum(),
        reference_texture_bytes: textures.iter().map(|t| t.reference_bytes).sum(),
        geometry_bytes: objects.iter().map(|o| o.bytes).sum(),
        reference_geometry_bytes: objects.iter().map(|o| o.uniform.bytes).sum(),
        triangles: objects.iter().map(|o| o.triangles).sum(),
        reference_triangles: objects.iter().map(|o| o.uniform.triangles).sum(),
    };
    let bake_ms = if options.plan.reproducible {
        0.0
    } else {
        start.elapsed().as_secs_f64() * 1e3
    };
    let manifest = Manifest {
        scene: scene.path.display().to_string(),
        plan: "plan.json".to_string(),
        textures,
        objects,
        totals,
        bake_ms,
    };
    write_json(&out.path().join("plan.json"), &plan)?;
    write_json(&out.path().join("manifest.json"), &manifest)?;
    print_bake(&manifest, options.verbose);
    out.publish()?;
    println!("baked into {}", options.out.display());
    Ok(())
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

fn print_bake(manifest: &Manifest, verbose: bool) {
    if verbose {
        println!(
            "{:<20} {:>11} {:>10} {:>10} {:>10} {:>12}",
            "texture", "size", "MB ref", "MB plan", "ms", "Mtexel/s"
        );
        for t in &manifest.textures {
            let texels = t.width as f64 * t.height as f64;
            println!(
                "{:<20} {:>11} {:>10.3} {:>10.3} {:>10.1} {:>12.2}",
                t.name,
                format!("{}x{}", t.width, t.height),
                megabytes(t.reference_bytes),
                megabytes(t.bytes),
                t.millis,
                texels / 1e6 / (t.millis / 1e3).max(1e-9)
            );
        }
    }
    let totals = &manifest.totals;
    println!(
        "texture memory: reference {:.3} MB, planned {:.3} MB ({:.2}x)",
        megabytes(totals.reference_texture_bytes),
        megabytes(totals.texture_bytes),
        totals.reference_texture_bytes as f64 / totals.texture_bytes.max(1) as f64
    );
    for o in &manifest.objects {
        let levels: Vec<u32> = o.regions.iter().map(|r| r.level).collect();
        let (min, max) = (
            levels.iter().min().unwrap_or(&0),
            levels.iter().max().unwrap_or(&0),
        );
        println!(
            "terrain {:?}: {} regions at levels {min}..{max}: {} triangles, {:.3} MB; uniform level {}: {} triangles, {:.3} MB ({:.2}x)",
            o.name,
            o.regions.len(),
            o.triangles,
            megabytes(o.bytes),
            o.uniform.level,
            o.uniform.triangles,
            megabytes(o.uniform.bytes),
            o.uniform.bytes as f64 / o.bytes.max(1) as f64
        );
    }
}
