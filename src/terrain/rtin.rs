//! A right-triangulated irregular network (RTIN) of a terrain: longest-edge bisection of a
//! `2^k + 1` grid of the displaced surface (Evans, Kirkpatrick and Townsend 2001), with the
//! error propagation of Agafonkin's Martini that makes two triangles sharing a hypotenuse split
//! together, so the mesh has no cracks without stitching. A triangle splits wherever the surface
//! at its hypotenuse's midpoint (or anywhere its descendants would split) strays from the
//! hypotenuse by more than the tolerance of the region there. It is the plan's terrain mesher by
//! default (`plan.subdivision.mesher: rtin`): the same footprints as region levels, spent
//! triangle by triangle where the surface bends instead of region by region.

use super::{Partition, Terrain, TerrainMesh};
use glam::{Vec2, Vec3};
use rayon::prelude::*;

/// The grid side (a power of two) the RTIN of `terrain` is cut from: four grid steps per
/// height-map texel, so that the surface between texels (a bilinear patch is twisted, a bicubic
/// one curved) can be followed, not only its samples; measured on the demo, two steps per texel
/// lose a third of the gain over uniform subdivision and eight gain nothing in lodplan's renderer.
/// At most [`MAX_RTIN_GRID`], which bounds what the RTIN holds (see [`rtin_bytes`]).
pub fn rtin_grid(terrain: &Terrain) -> u32 {
    (4 * texels_across(terrain))
        .next_power_of_two()
        .clamp(2, MAX_RTIN_GRID)
}

/// Texel steps along the height map's longer side.
fn texels_across(terrain: &Terrain) -> u32 {
    terrain.heightmap.width.max(terrain.heightmap.height).max(2) - 1
}

/// Grid steps per height-map texel along the map's longer side: 4 or more, fewer where the grid
/// stops at [`MAX_RTIN_GRID`].
pub fn rtin_steps_per_texel(terrain: &Terrain) -> f64 {
    rtin_grid(terrain) as f64 / texels_across(terrain) as f64
}

/// The largest RTIN grid side: a `4097^2` grid of positions and error ratios is 335 MB.
pub const MAX_RTIN_GRID: u32 = 4096;

/// Bytes an RTIN over a `grid` square holds at most while it is built: every grid point's
/// position and error ratio, and a mesh of every grid point.
pub fn rtin_bytes(grid: u32) -> u64 {
    let points = (grid as u64 + 1).pow(2);
    let mesh = crate::mesh::geometry_bytes(points as usize, 2 * (grid as usize).pow(2));
    points * (12 + 8) + mesh
}

/// The triangles of `tile` (region indices, ascending) of the RTIN of `terrain` over a
/// `(grid + 1)^2` grid in (u, v) (`grid` a power of two): a triangle is split at its
/// hypotenuse's midpoint while the surface there, or anywhere its descendants would split, is
/// farther from the hypotenuse than the tolerance of the region (of `partition`) holding that
/// midpoint (`tolerances`, world units, positive; infinite where nothing is asked). The bound
/// is propagated to ancestors, so two triangles sharing a hypotenuse split together: the mesh
/// has no cracks, and tiles cut from it meet vertex for vertex. A triangle belongs to the region
/// of its centroid; triangles come region by region, in the bisection's order within one.
pub fn rtin_tile(
    terrain: &Terrain,
    grid: u32,
    partition: &Partition,
    tolerances: &[f64],
    tile: &[u32],
) -> TerrainMesh {
    assert!(grid >= 2 && grid.is_power_of_two(), "RTIN grid {grid}");
    assert_eq!(
        tolerances.len(),
        partition.regions.len(),
        "one tolerance per region"
    );
    let side = grid as usize + 1;
    let uv = |x: usize, y: usize| Vec2::new(x as f32 / grid as f32, y as f32 / grid as f32);
    let position: Vec<Vec3> = (0..side * side)
        .into_par_iter()
        .map(|i| terrain.position(uv(i % side, i / side)))
        .collect();
    let region_of_leaf = partition.region_of_leaf();
    let region = |t: Vec2| region_of_leaf[terrain.leaf_of(t) as usize];
    let corners = bisect(grid as usize, &position, |x, y| {
        tolerances[region(uv(x, y)) as usize]
    });
    super::cut::cut_tile(
        terrain,
        |i| uv(i % side, i / side),
        |i| position[i],
        corners.into_iter().map(|c| counter_clockwise(c, side)),
        partition,
        tile,
    )
}

/// The leaves of the bisection tree over a `grid` square of `position`s (grid-point indices,
/// row-major): Martini's error propagation, then a descent that splits where the propagated
/// ratio of deviation to `tolerance(x, y)` at the hypotenuse's midpoint passes 1.
fn bisect(
    grid: usize,
    position: &[Vec3],
    tolerance: impl Fn(usize, usize) -> f64,
) -> Vec<[usize; 3]> {
    let side = grid + 1;
    let at = |x: usize, y: usize| y * side + x;
    // Per grid point, the largest (deviation / tolerance) it or its descendants must meet.
    let mut ratio = vec![0f64; side * side];
    let smallest = grid * grid;
    let triangles = smallest * 2 - 2;
    let parents = triangles - smallest;
    for i in (0..triangles).rev() {
        let [ax, ay, bx, by] = hypotenuse(i, grid);
        let (mx, my) = ((ax + bx) / 2, (ay + by) / 2);
        let (cx, cy) = (mx + my - ay, my + ax - mx);
        let chord = (position[at(ax, ay)] + position[at(bx, by)]) * 0.5;
        let m = at(mx, my);
        let mut r = (chord - position[m]).length() as f64 / tolerance(mx, my);
        if i < parents {
            r = r
                .max(ratio[at((ax + cx) / 2, (ay + cy) / 2)])
                .max(ratio[at((bx + cx) / 2, (by + cy) / 2)]);
        }
        ratio[m] = ratio[m].max(r);
    }
    let mut corners = Vec::new();
    let g = grid;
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
    corners
}

/// `t` (grid-point indices of a `side`-wide grid) wound counter-clockwise seen from +y in
/// (u, v) (u along x, v along z), like every terrain mesh lodplan builds.
fn counter_clockwise(t: [usize; 3], side: usize) -> [usize; 3] {
    let [a, b, c] = t.map(|v| [(v % side) as i64, (v / side) as i64]);
    let (e, f) = ([b[0] - a[0], b[1] - a[1]], [c[0] - a[0], c[1] - a[1]]);
    if e[1] * f[0] - e[0] * f[1] > 0 {
        t
    } else {
        [t[0], t[2], t[1]]
    }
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::{topology_report, EdgeTable};

    /// The whole RTIN of `t` (one leaf, one region) at one tolerance.
    fn whole(t: &Terrain, grid: u32, tolerance: f64) -> TerrainMesh {
        rtin_tile(t, grid, &t.leaf_grid(), &[tolerance], &[0])
    }

    #[test]
    fn a_plane_is_two_triangles_whatever_the_tolerance() {
        let t = Terrain::square_for_tests(9, |x, y| 0.05 * x + 0.02 * y);
        let built = whole(&t, 64, 1e-6);
        assert_eq!(built.mesh.triangles.len(), 2);
        assert_eq!(built.normals.len(), 4);
    }

    #[test]
    fn a_peak_refines_near_it_without_cracks_and_counter_clockwise() {
        let t = Terrain::square_for_tests(33, |x, y| {
            (-((x - 8.0).powi(2) + (y - 8.0).powi(2)) / 8.0).exp()
        });
        let mut last = 0;
        for tolerance in [0.1, 0.01, 0.001] {
            let mesh = whole(&t, 64, tolerance).mesh;
            // Crack-free: every edge has two triangles (the edge table refuses three, and two
            // that traverse it the same way), or one on the square's border.
            let edges = EdgeTable::new(&mesh.triangles).unwrap();
            let report = topology_report(mesh.positions.len(), &mesh.triangles).unwrap();
            assert_eq!(report.isolated_vertices, 0);
            let border = |v: u32| {
                let p = mesh.positions[v as usize];
                p.x.abs() > 1.999 || p.z.abs() > 1.999
            };
            for (e, ends) in edges.ends.iter().enumerate() {
                let [a, b] = *ends;
                assert!(
                    !edges.is_boundary(e as u32) || (border(a) && border(b)),
                    "edge {a}-{b} has one triangle inside the square"
                );
            }
            for t in &mesh.triangles {
                let [a, b, c] = t.map(|v| mesh.positions[v as usize]);
                assert!((b - a).cross(c - a).y > 0.0, "wound clockwise from above");
            }
            // Finer tolerances refine, near the peak (uv 0.25) and not in the flat corner.
            assert!(
                mesh.triangles.len() > last,
                "{tolerance}: {}",
                mesh.triangles.len()
            );
            last = mesh.triangles.len();
            let near = |p: Vec3, q: Vec2| (Vec2::new(p.x, p.z) - q).length() < 0.5;
            let around_peak = mesh
                .positions
                .iter()
                .filter(|&&p| near(p, Vec2::new(-1.0, -1.0)))
                .count();
            let far_corner = mesh
                .positions
                .iter()
                .filter(|&&p| near(p, Vec2::new(1.6, 1.6)))
                .count();
            assert!(
                around_peak > 4 * far_corner.max(1),
                "{tolerance}: {around_peak} vs {far_corner}"
            );
        }
    }
}
