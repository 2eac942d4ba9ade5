//! A peer for the plan's terrain: a right-triangulated irregular network (RTIN: longest-edge
//! bisection of a `2^k + 1` grid, Evans, Kirkpatrick and Townsend 2001; the error propagation of
//! Agafonkin's Martini) refined by the same prepass footprints as the plan, so that the two
//! differ only in where the triangles go: the plan refines whole regions to one level, the RTIN
//! splits a triangle wherever the surface strays from its hypotenuse by more than `pixel_error`
//! times the world length of a pixel there (the finest footprint of the plan's region over it,
//! from the bake's `plan.json`).
//!
//! `cargo run --release --example tin_probe -- SCENE BAKE PIXEL_ERROR [GRID]` replaces the OBJ of
//! every terrain in `BAKE` (a copy of a `lodplan bake` folder, one tile per terrain) with the
//! RTIN over a `GRID + 1` square grid (default 512, a power of two) of the displaced surface,
//! with the surface's own normals and UVs like a baked mesh; `lodplan render` and
//! `scripts/cycles_render.py` then draw it as they draw the plan. Prints its triangles.

use anyhow::{bail, Context, Result};
use glam::Vec2;
use lodplan::bake::Manifest;
use lodplan::lod::Plan;
use lodplan::mesh::write_obj;
use lodplan::scene::{load_scene, Geometry};
use lodplan::terrain::rtin;
use std::path::PathBuf;

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (scene, bake, pixel_error, grid) = match args.as_slice() {
        [s, b, e] => (s, b, e, "512"),
        [s, b, e, g] => (s, b, e, g.as_str()),
        _ => bail!("usage: tin_probe SCENE BAKE PIXEL_ERROR [GRID]"),
    };
    let scene = load_scene(&PathBuf::from(scene))?;
    let bake = PathBuf::from(bake);
    let pixel_error: f64 = pixel_error.parse().context("PIXEL_ERROR")?;
    if !(pixel_error.is_finite() && pixel_error > 0.0) {
        bail!("PIXEL_ERROR must be a positive number of pixels, not {pixel_error}");
    }
    let grid: u32 = grid.parse().context("GRID")?;
    if !grid.is_power_of_two() || grid < 2 {
        bail!("GRID must be a power of two, not {grid}");
    }
    let plan = Plan::load(&bake.join("plan.json"), &scene)?;
    let manifest = Manifest::load(&bake)?;
    for (object, planned) in scene.objects.iter().zip(&plan.objects) {
        let Geometry::Terrain(terrain) = &object.geometry else {
            continue;
        };
        let entry = (manifest.objects.iter().find(|e| e.name == object.name))
            .context("the bake has no such terrain")?;
        let [tile] = entry.tiles.as_slice() else {
            bail!("{}: baked in several tiles; bake it whole", object.name);
        };
        // Per leaf, its region's finest footprint (what the region's level was planned for);
        // unseen: no bound.
        let mut sigma = vec![f64::INFINITY; (terrain.leaves[0] * terrain.leaves[1]) as usize];
        for region in &planned.regions {
            for leaf in region.leaves.leaf_indices(terrain.leaves) {
                sigma[leaf] = region.world_per_pixel.unwrap_or(f64::INFINITY);
            }
        }
        let tolerance = |uv: Vec2| pixel_error * sigma[terrain.leaf_of(uv) as usize];
        let (mesh, normals) = rtin(terrain, grid, tolerance);
        let mut out = std::io::BufWriter::new(std::fs::File::create(bake.join(&tile.obj))?);
        write_obj(&mut out, &mesh, &normals)?;
        println!("{}: {} triangles", object.name, mesh.triangles.len());
    }
    Ok(())
}
