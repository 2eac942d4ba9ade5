//! A right-triangulated irregular network (RTIN) of a terrain: longest-edge bisection of a
//! `2^k + 1` grid of the displaced surface (Evans, Kirkpatrick and Townsend 2001), with the
//! error propagation of Agafonkin's Martini that makes two triangles sharing a hypotenuse split
//! together, so the mesh has no cracks without stitching. A triangle splits wherever the surface
//! at its hypotenuse's midpoint (or anywhere its descendants would split) strays from the
//! hypotenuse by more than a caller's tolerance there. It is the peer `examples/tin_probe.rs`
//! measures the plan's region levels against: the same footprints, spent triangle by triangle.

use super::Terrain;
use crate::mesh::TriMesh;
use glam::{Vec2, Vec3};

/// The RTIN of `terrain` over a `(grid + 1)^2` grid: a triangle is split at its hypotenuse's
/// midpoint while the surface there, or anywhere its descendants would split, is farther from
/// the hypotenuse than `tolerance` at that point; the bound is propagated to ancestors, so that
/// two triangles sharing a hypotenuse split together and the mesh has no cracks. `grid` is a
/// power of two; `tolerance` is positive (world units; infinite where nothing is asked).
pub fn rtin(terrain: &Terrain, grid: u32, tolerance: impl Fn(Vec2) -> f64) -> (TriMesh, Vec<Vec3>) {
    assert!(grid >= 2 && grid.is_power_of_two(), "RTIN grid {grid}");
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::{topology_report, EdgeTable};
    use crate::terrain::HeightMap;
    use glam::Mat4;

    /// A `side x side` height map of `h(x, y)` (texel coordinates) over a 4 x 4 terrain.
    fn terrain(side: u32, h: impl Fn(f32, f32) -> f32) -> Terrain {
        let values = (0..side * side)
            .map(|i| h((i % side) as f32, (i / side) as f32))
            .collect();
        let heightmap = HeightMap {
            path: "test".into(),
            width: side,
            height: side,
            values,
        };
        Terrain::for_tests(heightmap, Vec2::splat(4.0), Mat4::IDENTITY)
    }

    #[test]
    fn a_plane_is_two_triangles_whatever_the_tolerance() {
        let t = terrain(9, |x, y| 0.05 * x + 0.02 * y);
        let (mesh, normals) = rtin(&t, 64, |_| 1e-6);
        assert_eq!(mesh.triangles.len(), 2);
        assert_eq!(normals.len(), 4);
    }

    #[test]
    fn a_peak_refines_near_it_without_cracks_and_counter_clockwise() {
        let t = terrain(33, |x, y| {
            (-((x - 8.0).powi(2) + (y - 8.0).powi(2)) / 8.0).exp()
        });
        let mut last = 0;
        for tolerance in [0.1, 0.01, 0.001] {
            let (mesh, _) = rtin(&t, 64, |_| tolerance);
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
