//! A peer for the plan's terrain: a right-triangulated irregular network (RTIN: longest-edge
//! bisection of a `2^k + 1` grid, Evans, Kirkpatrick and Townsend 2001; the error propagation of
//! Agafonkin's Martini) refined by the same prepass footprints as the plan, so that the two
//! differ only in where the triangles go: the plan refines whole regions to one level, the RTIN
//! splits a triangle wherever the surface strays from its hypotenuse by more than `pixel_error`
//! times the world length of a pixel there (each leaf's finest footprint, from the bake's
//! `plan.json`).
//!
//! `cargo run --release --example tin_probe -- SCENE BAKE PIXEL_ERROR [GRID]` replaces the OBJ of
//! every terrain in `BAKE` (a copy of a `lodplan bake` folder, one tile per terrain) with the
//! RTIN over a `GRID + 1` square grid (default 512, a power of two) of the displaced surface,
//! with the surface's own normals and UVs like a baked mesh; `lodplan render` and
//! `scripts/cycles_render.py` then draw it as they draw the plan. Prints its triangles.

use anyhow::{bail, Context, Result};
use glam::{Vec2, Vec3};
use lodplan::bake::Manifest;
use lodplan::lod::Plan;
use lodplan::mesh::{write_obj, TriMesh};
use lodplan::scene::{load_scene, Geometry, Terrain};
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
        // Each leaf's finest footprint (a region's is its leaves' finest); unseen: no bound.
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

/// The RTIN of `terrain` over a `(grid + 1)^2` grid: a triangle is split at its hypotenuse's
/// midpoint while the surface there, or anywhere its descendants would split, is farther from
/// the hypotenuse than `tolerance` at that point; the bound is propagated to ancestors, so that
/// two triangles sharing a hypotenuse split together and the mesh has no cracks.
fn rtin(terrain: &Terrain, grid: u32, tolerance: impl Fn(Vec2) -> f64) -> (TriMesh, Vec<Vec3>) {
    let side = grid as usize + 1;
    let uv = |x: usize, y: usize| Vec2::new(x as f32 / grid as f32, y as f32 / grid as f32);
    let position: Vec<Vec3> = (0..side * side)
        .map(|i| terrain.position(uv(i % side, i / side)))
        .collect();
    let at = |x: usize, y: usize| y * side + x;
    // Per grid point, the largest (deviation / tolerance) it or its descendants must meet.
    let mut ratio = vec![0f64; side * side];
    let smallest = grid as usize * grid as usize;
    let triangles = smallest * 2 - 2;
    let parents = triangles - smallest;
    for i in (0..triangles).rev() {
        let [ax, ay, bx, by] = hypotenuse(i, grid as usize);
        let (mx, my) = ((ax + bx) / 2, (ay + by) / 2);
        let (cx, cy) = (mx + my - ay, my + ax - mx);
        let chord = (position[at(ax, ay)] + position[at(bx, by)]) * 0.5;
        let m = at(mx, my);
        let mut r = (chord - position[m]).length() as f64 / tolerance(uv(mx, my));
        if i < parents {
            r = r
                .max(ratio[at((ax + cx) / 2, (ay + cy) / 2)])
                .max(ratio[at((bx + cx) / 2, (by + cy) / 2)]);
        }
        ratio[m] = ratio[m].max(r);
    }
    let mut corners = Vec::new();
    let g = grid as usize;
    let mut stack = vec![[0, 0, g, g, g, 0], [g, g, 0, 0, 0, g]];
    while let Some([ax, ay, bx, by, cx, cy]) = stack.pop() {
        let (mx, my) = ((ax + bx) / 2, (ay + by) / 2);
        if ax.abs_diff(cx) + ay.abs_diff(cy) > 1 && ratio[at(mx, my)] > 1.0 {
            stack.push([bx, by, cx, cy, mx, my]);
            stack.push([cx, cy, ax, ay, mx, my]);
        } else {
            corners.push([at(ax, ay), at(bx, by), at(cx, cy)]);
        }
    }
    // Only the grid points in use, numbered in grid order; counter-clockwise seen from above.
    let mut index = vec![u32::MAX; side * side];
    for &c in corners.iter().flatten() {
        index[c] = 0;
    }
    let used: Vec<usize> = (0..side * side).filter(|&i| index[i] == 0).collect();
    for (n, &i) in used.iter().enumerate() {
        index[i] = n as u32;
    }
    let triangles = corners
        .iter()
        .map(|&[a, b, c]| {
            let up = (position[b] - position[a])
                .cross(position[c] - position[a])
                .y;
            let [a, b, c] = [a, b, c].map(|v| index[v]);
            if up >= 0.0 {
                [a, b, c]
            } else {
                [a, c, b]
            }
        })
        .collect();
    let uvs: Vec<Vec2> = used.iter().map(|&i| uv(i % side, i / side)).collect();
    let normals = uvs.iter().map(|&t| terrain.normal(t)).collect();
    let mesh = TriMesh {
        positions: used.iter().map(|&i| position[i]).collect(),
        uvs: Some(uvs),
        triangles,
    };
    (mesh, normals)
}

/// The hypotenuse `[ax, ay, bx, by]` of triangle `i` of the bisection tree over a `grid`
/// square (Martini's numbering: ids from 2, a bit per bisection).
fn hypotenuse(i: usize, grid: usize) -> [usize; 4] {
    let mut id = i + 2;
    let (mut ax, mut ay, mut bx, mut by, mut cx, mut cy) = (0, 0, 0, 0, 0, 0);
    if id & 1 == 1 {
        (bx, by, cx) = (grid, grid, grid);
    } else {
        (ax, ay, cy) = (grid, grid, grid);
    }
    id >>= 1;
    while id > 1 {
        let (mx, my) = ((ax + bx) / 2, (ay + by) / 2);
        if id & 1 == 1 {
            (bx, by, ax, ay) = (ax, ay, cx, cy);
        } else {
            (ax, ay, bx, by) = (bx, by, cx, cy);
        }
        (cx, cy) = (mx, my);
        id >>= 1;
    }
    [ax, ay, bx, by]
}
