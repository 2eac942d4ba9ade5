//! Geometric error: how far a baked terrain lies from its height field (in world units and in
//! rendered pixels), and the symmetric Hausdorff distance between two meshes by surface sampling.

use super::cell_guess::CellGuess;
use crate::scene::{Camera, Resolution, TriMesh};
use crate::terrain::Terrain;
use glam::{Vec2, Vec3, Vec3A};
use obvhs::aabb::Aabb;
use obvhs::bvh2::{builder::build_bvh2, node::Bvh2Node, Bvh2};
use obvhs::triangle::Triangle;
use obvhs::BvhBuildParams;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::sync::atomic::{AtomicU32, Ordering};

/// Most samples along a triangle edge; keeps huge coarse triangles from costing minutes.
const MAX_SAMPLES_PER_EDGE: u32 = 64;
const _: () = assert!(
    MAX_SAMPLES_PER_EDGE <= u8::MAX as u32,
    "segments are stored as bytes"
);

/// How far a terrain mesh is from its height field.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct TerrainError {
    /// Largest distance between the mesh and the height field at the same (u, v): vertical in
    /// the terrain's frame.
    pub max_vertical: f64,
    /// Root mean square of that distance over the surface (area-weighted).
    pub rms_vertical: f64,
    /// Largest on-screen length of that distance, in rendered pixels, over points inside any
    /// camera's frustum (occlusion ignored: a bound, not a visibility-weighted measure).
    pub max_screen_px: f64,
}

/// Barycentric sample points of a triangle: the regular grid with `k` segments per edge.
fn barycentric_grid(k: u32) -> impl Iterator<Item = (f32, f32)> {
    (0..=k).flat_map(move |i| (0..=k - i).map(move |j| (i as f32 / k as f32, j as f32 / k as f32)))
}

/// Compares a baked terrain mesh (whose UVs are the terrain's (u, v)) against the height field
/// it approximates. Each triangle is sampled at about two points per height-map texel.
pub fn terrain_error(
    terrain: &Terrain,
    mesh: &TriMesh,
    cameras: &[Camera],
    render: Resolution,
) -> TerrainError {
    let Some(uvs) = mesh.uvs.as_ref() else {
        return TerrainError::default();
    };
    let texels = terrain.heightmap.width.max(terrain.heightmap.height) as f32;
    let aspect = render.width as f32 / render.height as f32;
    let projections: Vec<_> = cameras.iter().map(|c| c.view_proj(aspect)).collect();
    let half = Vec2::new(render.width as f32, render.height as f32) * 0.5;
    let to_pixels = |clip: glam::Vec4| {
        let ndc = clip.truncate() / clip.w;
        (clip.w > 0.0 && ndc.x.abs() <= 1.0 && ndc.y.abs() <= 1.0 && (0.0..=1.0).contains(&ndc.z))
            .then(|| Vec2::new(ndc.x, ndc.y) * half)
    };
    let per_triangle: Vec<(f64, f64, f64, f64)> = mesh
        .triangles
        .par_iter()
        .map(|tri| {
            let p = tri.map(|v| mesh.positions[v as usize]);
            let t = tri.map(|v| uvs[v as usize]);
            let longest = [t[1] - t[0], t[2] - t[1], t[0] - t[2]]
                .iter()
                .map(|e| e.length())
                .fold(0.0f32, f32::max);
            let k = ((2.0 * longest * texels).ceil() as u32).clamp(1, MAX_SAMPLES_PER_EDGE);
            let area = 0.5 * (p[1] - p[0]).cross(p[2] - p[0]).length() as f64;
            let (mut max, mut sum_sq, mut max_px, mut count) = (0.0f64, 0.0f64, 0.0f64, 0u32);
            for (a, b) in barycentric_grid(k) {
                let w = 1.0 - a - b;
                let on_mesh = p[0] * w + p[1] * a + p[2] * b;
                let truth = terrain.position(t[0] * w + t[1] * a + t[2] * b);
                let d = on_mesh.distance(truth) as f64;
                max = max.max(d);
                sum_sq += d * d;
                count += 1;
                for m in &projections {
                    let points = (
                        to_pixels(*m * on_mesh.extend(1.0)),
                        to_pixels(*m * truth.extend(1.0)),
                    );
                    if let (Some(x), Some(y)) = points {
                        max_px = max_px.max(x.distance(y) as f64);
                    }
                }
            }
            (max, sum_sq / count as f64 * area, area, max_px)
        })
        .collect();
    let area: f64 = per_triangle.iter().map(|r| r.2).sum();
    TerrainError {
        max_vertical: per_triangle.iter().map(|r| r.0).fold(0.0, f64::max),
        rms_vertical: (per_triangle.iter().map(|r| r.1).sum::<f64>() / area.max(f64::MIN_POSITIVE))
            .sqrt(),
        max_screen_px: per_triangle.iter().map(|r| r.3).fold(0.0, f64::max),
    }
}

/// A mesh's triangles for closest-point searches: a BVH2 over clusters of consecutive triangles
/// (meshes emit neighbours side by side: a lattice row, a region, an insertion's splits), read
/// from the mesh itself. On the demo's 4.5 M-triangle reference a BVH of single triangles and
/// their copies held about 1.2 GB at its build (PLOC's buffers, the nodes, 48-byte triangles),
/// the largest part of `compare`'s peak; clusters of 8 ([`crate::trace::triangles_per_cluster`])
/// hold an eighth of the nodes.
struct PointQuery<'m> {
    mesh: &'m TriMesh,
    /// Triangles per cluster: the BVH's primitive `c` is triangles `c * cluster..` of `order`.
    cluster: usize,
    /// The mesh's triangles in the order clusters take them ([`crate::trace::cluster_order`]);
    /// empty for single triangles, which keep the mesh's.
    order: Vec<u32>,
    bvh: Bvh2,
    /// A triangle near any point, by the grid cell it falls in: the search's second try when
    /// the previous point's nearest triangle is too far.
    guess: CellGuess,
}

impl<'m> PointQuery<'m> {
    fn new(mesh: &'m TriMesh) -> Self {
        Self::clustered(
            mesh,
            crate::trace::triangles_per_cluster(mesh.triangles.len()),
        )
    }

    fn clustered(mesh: &'m TriMesh, cluster: usize) -> Self {
        let order = match cluster {
            1 => Vec::new(),
            _ => crate::trace::cluster_order(&mesh.positions, &mesh.triangles),
        };
        let boxes: Vec<Aabb> = ((0..mesh.triangles.len()).into_par_iter().step_by(cluster))
            .map(|first| {
                let mut aabb = Aabb::empty();
                for t in first..(first + cluster).min(mesh.triangles.len()) {
                    let corners = mesh.triangles[order.get(t).map_or(t, |&o| o as usize)];
                    for v in corners {
                        aabb.extend(Vec3A::from(mesh.positions[v as usize]));
                    }
                }
                aabb
            })
            .collect();
        let bvh = build_bvh2(
            &boxes,
            crate::trace::clustered_params(BvhBuildParams::fast_build(), cluster),
            &mut Default::default(),
        );
        // Indexed like `triangle`: in the clusters' order.
        let guess = CellGuess::new(mesh.triangles.len(), |t| {
            let corners = mesh.triangles[order.get(t).map_or(t, |&o| o as usize)];
            corners
                .map(|v| mesh.positions[v as usize])
                .iter()
                .sum::<Vec3>()
                / 3.0
        });
        Self {
            mesh,
            cluster,
            order,
            bvh,
            guess,
        }
    }

    /// The `t`-th triangle in the clusters' order.
    fn triangle(&self, t: usize) -> Triangle {
        let t = self.order.get(t).map_or(t, |&o| o as usize);
        let [v0, v1, v2] =
            self.mesh.triangles[t].map(|v| Vec3A::from(self.mesh.positions[v as usize]));
        Triangle { v0, v1, v2 }
    }

    /// Distance from `p` to the mesh when it is at least `floor`, `None` when some triangle
    /// lies nearer than `floor`. The search first tries the triangle nearest to the previous
    /// point (`near`: consecutive samples of a fine mesh lie side by side, so it usually settles
    /// the point at once), then the triangle `p`'s grid cell names ([`CellGuess`]: samples of a
    /// coarse mesh lie farther apart than the target's triangles), then descends the BVH
    /// nearest-first, skipping every box farther than the best triangle so far and stopping at
    /// the first leaf that brings it under `floor`. Exact: the minimum over every triangle that
    /// could hold it, the same value whatever `floor`, `near` and the guess are when it is
    /// returned.
    fn distance_beyond(&self, p: Vec3, floor: f32, near: &mut Neighbourhood) -> Option<f32> {
        let nodes = &self.bvh.nodes;
        let triangles = self.mesh.triangles.len();
        let (Some(root), true) = (nodes.first(), near.triangle < triangles) else {
            return Some(f32::INFINITY);
        };
        let mut best = point_triangle_distance(p, &self.triangle(near.triangle));
        if best < floor {
            return None;
        }
        if let Some(t) = self.guess.triangle(p).filter(|&t| t != near.triangle) {
            let d = point_triangle_distance(p, &self.triangle(t));
            if d < best {
                (best, near.triangle) = (d, t);
            }
            if best < floor {
                return None;
            }
        }
        let pa = Vec3A::from(p);
        let box_distance2 = |node: &Bvh2Node| {
            let aabb = node.aabb();
            (aabb.min - pa)
                .max(pa - aabb.max)
                .max(Vec3A::ZERO)
                .length_squared()
        };
        let stack = &mut near.stack;
        stack.clear();
        stack.push((box_distance2(root), 0));
        while let Some((d2, index)) = stack.pop() {
            if d2 >= best * best {
                continue;
            }
            let node = &nodes[index as usize];
            if node.is_leaf() {
                for i in node.first_index..node.first_index + node.prim_count {
                    let first = self.bvh.primitive_indices[i as usize] as usize * self.cluster;
                    for t in first..(first + self.cluster).min(triangles) {
                        let d = point_triangle_distance(p, &self.triangle(t));
                        if d < best {
                            (best, near.triangle) = (d, t);
                        }
                    }
                }
                if best < floor {
                    return None;
                }
                continue;
            }
            let children = [node.first_index, node.first_index + 1]
                .map(|c| (box_distance2(&nodes[c as usize]), c));
            // The nearer child goes on top, so it is searched first.
            let [near, far] = if children[0].0 <= children[1].0 {
                children
            } else {
                [children[1], children[0]]
            };
            for child in [far, near] {
                if child.0 < best * best {
                    stack.push(child);
                }
            }
        }
        Some(best)
    }
}

/// What one thread's closest-point searches carry from point to point: the triangle nearest
/// to the last point, and the descent's stack (allocated once).
#[derive(Default)]
struct Neighbourhood {
    triangle: usize,
    stack: Vec<(f32, u32)>,
}

/// Sample points on a mesh's surface: every vertex, and about `budget` more spread by area. A
/// mesh with fewer vertices and triangles than the budget keeps every triangle's centroid too,
/// and a grid on each triangle larger than the budget's spacing. On a denser mesh the small
/// triangles give a centroid each time the area walked over them passes another
/// `1 / density`. Its vertices stay: on a height field, where two meshes are farthest apart
/// lies at a vertex of one of them (their vertical distance is linear between), and a
/// reference's vertices are its samples of the surface. Every centroid of the demo's
/// 4.5 M-triangle reference as well made 6.7 M samples for a budget of 200 k, each searched
/// against every mesh of the sweep: a third of `compare`'s Hausdorff time, for centroids that
/// lie within a tiny triangle of three vertices.
fn surface_samples(mesh: &TriMesh, budget: usize) -> Vec<Vec3> {
    let area = |t: &[u32; 3]| {
        let [a, b, c] = t.map(|v| mesh.positions[v as usize]);
        0.5 * (b - a).cross(c - a).length()
    };
    let total: f32 = mesh.triangles.iter().map(area).sum();
    let density = budget as f32 / total.max(f32::MIN_POSITIVE);
    let dense = mesh.positions.len() + mesh.triangles.len() > budget;
    // Segments per edge of each triangle (at most MAX_SAMPLES_PER_EDGE, so a byte), found once:
    // they size the samples, allocated once, and then place them.
    let segments: Vec<u8> = (mesh.triangles.par_iter())
        .map(|t| {
            ((2.0 * area(t) * density).sqrt().ceil() as u32).clamp(1, MAX_SAMPLES_PER_EDGE) as u8
        })
        .collect();
    let grid = |k: u32| {
        if k > 1 {
            ((k + 1) * (k + 2) / 2) as usize
        } else {
            0
        }
    };
    let grids: usize = segments.iter().map(|&k| grid(k as u32)).sum();
    let centroids = match dense {
        // Every grid's triangle's, at most `budget` of the others.
        true => budget + segments.iter().filter(|&&k| k > 1).count(),
        false => mesh.triangles.len(),
    };
    let mut samples = Vec::with_capacity(mesh.positions.len() + centroids + grids);
    samples.extend_from_slice(&mesh.positions);
    // Expected samples of the small triangles walked since the last centroid of theirs.
    let mut walked = 0.0f32;
    for (t, &k) in mesh.triangles.iter().zip(&segments) {
        let [a, b, c] = t.map(|v| mesh.positions[v as usize]);
        let k = k as u32;
        if dense && k == 1 {
            walked += area(t) * density;
            if walked < 1.0 {
                continue;
            }
            walked -= 1.0;
        }
        samples.push((a + b + c) / 3.0);
        if k > 1 {
            samples.extend(barycentric_grid(k).map(|(u, v)| a * (1.0 - u - v) + b * u + c * v));
        }
    }
    samples
}

/// Symmetric Hausdorff distance between two meshes, from about `samples` surface samples on
/// each (so a lower bound that converges from below as `samples` grows).
pub fn hausdorff(a: &TriMesh, b: &TriMesh, samples: usize) -> f64 {
    HausdorffTarget::new(b, samples).distance(a)
}

/// A mesh prepared once for the Hausdorff distances of many meshes to it (`compare` measures
/// every point against one reference): its closest-point BVH and its surface samples, which
/// [`hausdorff`] would otherwise rebuild for every call.
pub struct HausdorffTarget<'a> {
    mesh: &'a TriMesh,
    query: PointQuery<'a>,
    samples: Vec<Vec3>,
    budget: usize,
}

impl<'a> HausdorffTarget<'a> {
    /// Prepares `mesh`, sampled with `samples` surface points (as each compared mesh is).
    pub fn new(mesh: &'a TriMesh, samples: usize) -> Self {
        Self {
            mesh,
            query: PointQuery::new(mesh),
            samples: surface_samples(mesh, samples),
            budget: samples,
        }
    }

    /// The symmetric Hausdorff distance between `other` and the target, world units: the
    /// largest distance from a sample of either surface to the other.
    pub fn distance(&self, other: &TriMesh) -> f64 {
        if other.triangles.is_empty() || self.mesh.triangles.is_empty() {
            return 0.0;
        }
        // The sweep scores the reference itself too; every sample would search to a leaf.
        if other.triangles == self.mesh.triangles && other.positions == self.mesh.positions {
            return 0.0;
        }
        // `other`'s BVH build is serial: the parallel search the other way runs beside it.
        let (to_target, query) = rayon::join(
            || farthest(&surface_samples(other, self.budget), &self.query),
            || PointQuery::new(other),
        );
        let from_target = farthest(&self.samples, &query);
        to_target.max(from_target) as f64
    }
}

/// The largest distance from `points` to the mesh `query` holds. Only the largest counts, so a
/// point is given up as soon as the mesh has a triangle nearer than the largest distance found
/// so far (the early break of Taha and Hanbury, "An efficient algorithm for calculating the exact
/// Hausdorff distance", 2015): most points end at their first leaf. The result is exact and the
/// same whatever the order the threads take the points in: the farthest point is never given up,
/// and its distance is the full search's.
fn farthest(points: &[Vec3], query: &PointQuery) -> f32 {
    // Non-negative floats order like their bits, so the running maximum is one atomic integer.
    let largest = AtomicU32::new(0.0f32.to_bits());
    let search = |chunk: &[Vec3]| {
        let mut near = Neighbourhood::default();
        for &p in chunk {
            let floor = f32::from_bits(largest.load(Ordering::Relaxed));
            if let Some(d) = query.distance_beyond(p, floor, &mut near) {
                largest.fetch_max(d.to_bits(), Ordering::Relaxed);
            }
        }
    };
    // A few points spread over the set first: their largest distance is a floor that every
    // chunk can break on from its first point (each would otherwise start from 0).
    let spread: Vec<Vec3> = (points.iter().step_by((points.len() / 1024).max(1)))
        .copied()
        .collect();
    spread.par_chunks(64).for_each(search);
    points.par_chunks(4096).for_each(search);
    f32::from_bits(largest.into_inner())
}

/// Euclidean distance from `p` to triangle `t` (Ericson, Real-Time Collision Detection, 5.1.5).
fn point_triangle_distance(p: Vec3, t: &Triangle) -> f32 {
    let (a, b, c) = (Vec3::from(t.v0), Vec3::from(t.v1), Vec3::from(t.v2));
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(ap), ac.dot(ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return p.distance(a);
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(bp), ac.dot(bp));
    if d3 >= 0.0 && d4 <= d3 {
        return p.distance(b);
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return p.distance(a + ab * (d1 / (d1 - d3)));
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(cp), ac.dot(cp));
    if d6 >= 0.0 && d5 <= d6 {
        return p.distance(c);
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return p.distance(a + ac * (d2 / (d2 - d6)));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return p.distance(b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6))));
    }
    let denom = 1.0 / (va + vb + vc);
    if !denom.is_finite() {
        // Degenerate triangle: the nearest of its corners is close enough.
        return p.distance(a).min(p.distance(b)).min(p.distance(c));
    }
    p.distance(a + ab * (vb * denom) + ac * (vc * denom))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square(z: f32, cells: u32) -> TriMesh {
        let mut positions = Vec::new();
        for j in 0..=cells {
            for i in 0..=cells {
                positions.push(Vec3::new(
                    i as f32 / cells as f32,
                    j as f32 / cells as f32,
                    z,
                ));
            }
        }
        let n = cells + 1;
        let mut triangles = Vec::new();
        for j in 0..cells {
            for i in 0..cells {
                let v = j * n + i;
                triangles.push([v, v + 1, v + n + 1]);
                triangles.push([v, v + n + 1, v + n]);
            }
        }
        TriMesh {
            positions,
            uvs: None,
            triangles,
        }
    }

    #[test]
    fn parallel_squares_are_their_offset_apart() {
        let d = hausdorff(&square(0.0, 4), &square(0.3, 7), 2000);
        assert!((d - 0.3).abs() < 1e-5, "{d}");
        assert!(hausdorff(&square(0.0, 3), &square(0.0, 3), 500) < 1e-6);
    }

    #[test]
    fn a_bump_is_found_from_the_flat_side_too() {
        let flat = square(0.0, 8);
        let mut bumped = flat.clone();
        bumped.positions[4 * 9 + 4].z = 0.5;
        let d = hausdorff(&flat, &bumped, 5000);
        assert!((d - 0.5).abs() < 1e-5, "{d}");
    }

    #[test]
    fn the_early_break_gives_the_brute_force_maximum_exactly() {
        // A bumpy surface and points scattered above and below it, in an order that makes the
        // running maximum grow late: the answer is the exhaustive max-min, bit for bit.
        let mut bumpy = square(0.0, 12);
        for (i, p) in bumpy.positions.iter_mut().enumerate() {
            p.z = ((i * 7919) % 13) as f32 * 0.01;
        }
        let query = PointQuery::new(&bumpy);
        let points: Vec<Vec3> = (0..20_000)
            .map(|i| {
                let h = |k: usize| ((i * k + 17) % 1009) as f32 / 1009.0;
                Vec3::new(
                    h(31) * 1.4 - 0.2,
                    h(57) * 1.4 - 0.2,
                    (h(91) - 0.5) * (i as f32 / 8e3),
                )
            })
            .collect();
        let exhaustive = points
            .iter()
            .map(|&p| {
                (0..bumpy.triangles.len())
                    .map(|t| point_triangle_distance(p, &query.triangle(t)))
                    .fold(f32::INFINITY, f32::min)
            })
            .fold(0.0f32, f32::max);
        assert!(exhaustive > 0.5, "{exhaustive}");
        assert_eq!(farthest(&points, &query), exhaustive);
        // Clusters of consecutive triangles (the huge reference's) give the same answer, the
        // last cluster short.
        for cluster in [2, 8, 5] {
            let clustered = PointQuery::clustered(&bumpy, cluster);
            assert_eq!(farthest(&points, &clustered), exhaustive, "{cluster}");
        }
    }

    #[test]
    fn a_mesh_denser_than_the_budget_keeps_its_vertices_and_about_the_budget_more() {
        // 80 k triangles and 40 k vertices for a budget of 5 k: every vertex, not every centroid.
        let dense = square(0.0, 200);
        let samples = surface_samples(&dense, 5000);
        let vertices = dense.positions.len();
        assert_eq!(samples[..vertices], dense.positions[..]);
        let centroids = samples.len() - vertices;
        assert!((4990..=5000).contains(&centroids), "{centroids}");
        let mut cells = [0u32; 100];
        for p in &samples[vertices..] {
            let cell = |x: f32| ((x * 10.0) as usize).min(9);
            cells[cell(p.y) * 10 + cell(p.x)] += 1;
        }
        // 50 per tenth-square cell on average: every cell within a fifth of it.
        assert!(cells.iter().all(|&n| (40..=60).contains(&n)), "{cells:?}");
        // A coarse mesh keeps its vertices and centroids whatever it adds.
        let coarse = square(0.0, 4);
        let samples = surface_samples(&coarse, 5000);
        assert!(coarse.positions.iter().all(|v| samples.contains(v)));
        let d = hausdorff(&dense, &square(0.3, 7), 5000);
        assert!((d - 0.3).abs() < 1e-5, "{d}");
    }

    #[test]
    fn a_prepared_target_measures_both_ways_for_every_mesh() {
        // One reference, several meshes: each distance is the one-off function's, and the bump
        // is found whichever side holds it.
        let flat = square(0.0, 8);
        let target = HausdorffTarget::new(&flat, 5000);
        let mut bumped = flat.clone();
        bumped.positions[4 * 9 + 4].z = 0.5;
        for mesh in [square(0.3, 7), bumped, square(0.0, 3)] {
            let d = target.distance(&mesh);
            assert_eq!(d, hausdorff(&mesh, &flat, 5000));
        }
        let coarse = square(0.0, 2);
        let dent = HausdorffTarget::new(&coarse, 5000);
        let mut dented = square(0.0, 8);
        dented.positions[4 * 9 + 4].z = -0.25;
        assert!((dent.distance(&dented) - 0.25).abs() < 1e-5);
        assert_eq!(target.distance(&TriMesh::default()), 0.0);
    }
}
