//! A terrain's tangent-space normal map baked against one mesh's own frame: the vertices carry
//! the height field's normals and tangents, and every texel stores the surface's normal in the
//! frame the renderer interpolates there from them.
//!
//! The flat frame ([`super::TangentFrame`]) makes one map serve every mesh, but it gives every
//! vertex the undisplaced plane's normal, and renderers read that normal for more than the
//! map's frame: Blender 3.x's Cycles counts light below the interpolated normal's horizon as
//! transmission, so a slope lit by the sky gets none from below the horizontal (measured: sky
//! light 8 % short over mountains), and a viewer without normal maps shades the terrain flat.
//! This frame is what game and film bakers write (a high-resolution surface baked into a low
//! one's MikkTSpace frame): the map belongs to its mesh. Its cost: the map holds the normal at
//! texel centres in a frame that turns between them, so a renderer's bilinear lookup is a little
//! off where the frame turns fast (Cycles' normal pass on the ground fixture's plan, against the
//! object-space map: 0.07 degrees at the median, 2.4 at the 90th percentile).

use super::Terrain;
use crate::mesh::TriMesh;
use glam::{DVec2, Mat3, Vec2, Vec3, Vec4};
use serde::{Deserialize, Serialize};

/// Which frame a terrain's glTF normal map (`normalTexture`) is baked in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NormalFrame {
    /// The flat domain's frame on every vertex: one map for every level and tile.
    Flat,
    /// The mesh's own: the height field's normals and tangents on its vertices, the map baked
    /// against them (one map per tile, the window of the terrain's map it reads). The default:
    /// Cycles shades it as the surface.
    #[default]
    Mesh,
}

/// Per vertex, the tangent (xyz, along +u and orthogonal to the vertex's normal) and glTF's
/// handedness (w: the bitangent is `cross(normal, tangent) * w`), as MikkTSpace makes them:
/// each triangle's `dP/du` projected onto the vertex's tangent plane and normalized, summed
/// with the corner's angle between its edges, also projected, as weight; the handedness is the
/// sign of the triangles' UV area. Blender computes MikkTSpace itself on import (it reads no
/// TANGENT), so the map must be baked against what it computes. Measured against Blender 3.4:
/// every corner of the ground fixture's plan within 0.05 degrees; the demo's within 0.015 at
/// the 99th percentile, but 33 of its 169 k corners, on near-vertical coastal cliffs where the
/// triangles' `dP/du` cancel in the vertex's tangent plane, more than 5 off (neither side can
/// pin such a tangent down).
pub fn vertex_tangents(mesh: &TriMesh, normals: &[Vec3]) -> Vec<Vec4> {
    let uvs = mesh.uvs.as_deref().expect("terrain meshes carry UVs");
    let mut sums = vec![(Vec3::ZERO, 0.0f32); mesh.positions.len()];
    for triangle in &mesh.triangles {
        let corners = triangle.map(|v| v as usize);
        let p = corners.map(|v| mesh.positions[v]);
        let t = corners.map(|v| uvs[v]);
        let (e1, e2, d1, d2) = (p[1] - p[0], p[2] - p[0], t[1] - t[0], t[2] - t[0]);
        let det = d1.perp_dot(d2);
        if det == 0.0 {
            continue;
        }
        let along_u = (e1 * d2.y - e2 * d1.y) / det;
        for (k, &v) in corners.iter().enumerate() {
            let n = normals[v];
            let flat = |d: Vec3| (d - n * n.dot(d)).normalize_or_zero();
            let (a, b) = (flat(p[(k + 1) % 3] - p[k]), flat(p[(k + 2) % 3] - p[k]));
            let angle = a.dot(b).clamp(-1.0, 1.0).acos();
            sums[v].0 += flat(along_u) * angle;
            sums[v].1 += det.signum() * angle;
        }
    }
    (sums.into_iter().zip(normals))
        .map(|((sum, handedness), &n)| {
            let tangent = sum
                .try_normalize()
                .unwrap_or_else(|| n.any_orthonormal_vector());
            tangent.extend(if handedness < 0.0 { -1.0 } else { 1.0 })
        })
        .collect()
}

/// A window of a normal map: texels `corner..corner + size` of a `map`-sized map, the part one
/// tile's mesh reads. A tiled bake gives each tile its own frame, so each tile its own map, but
/// only of the texels its triangles reach.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct TexelWindow {
    /// The whole map's width and height.
    pub map: [u32; 2],
    /// The window's first column and row (row 0 on top).
    pub corner: [u32; 2],
    /// Its width and height.
    pub size: [u32; 2],
}

impl TexelWindow {
    /// The whole map.
    pub fn whole(map: [u32; 2]) -> Self {
        Self {
            map,
            corner: [0, 0],
            size: map,
        }
    }

    /// The texels a bilinear lookup anywhere in the bounding box of `uvs` (lodplan's v-up)
    /// reads: from the texel whose centre is at or before the box's first point to the one
    /// after its last, within the map. Texel `(x, y)` is centred at `u = (x + 0.5) / width`,
    /// `v = 1 - (y + 0.5) / height`.
    pub fn around(map: [u32; 2], uvs: &[Vec2]) -> Self {
        let (lo, hi) = (uvs.iter()).fold((Vec2::MAX, Vec2::MIN), |(lo, hi), &uv| {
            (lo.min(uv), hi.max(uv))
        });
        let span = |from: f32, to: f32, n: u32| {
            let centre = |t: f32| f64::from(t) * f64::from(n) - 0.5;
            let first = centre(from).floor().clamp(0.0, f64::from(n)) as u32;
            let end = (centre(to).floor() + 2.0).clamp(f64::from(first), f64::from(n)) as u32;
            (first, end - first)
        };
        if uvs.is_empty() {
            return Self {
                map,
                corner: [0, 0],
                size: [0, 0],
            };
        }
        // Rows count from the top: v's high end is the first row.
        let (x0, w) = span(lo.x, hi.x, map[0]);
        let (y0, h) = span(1.0 - hi.y, 1.0 - lo.y, map[1]);
        Self {
            map,
            corner: [x0, y0],
            size: [w, h],
        }
    }

    /// Whether it is the whole map.
    pub fn is_whole(&self) -> bool {
        *self == Self::whole(self.map)
    }

    /// Texels in it.
    pub fn texels(&self) -> u64 {
        u64::from(self.size[0]) * u64::from(self.size[1])
    }

    /// `(offset, scale)` of glTF's `KHR_texture_transform` (v-down UVs, `uv * scale +
    /// offset`) that takes the whole map's UVs to the window's: texel `corner` of the map is
    /// texel 0 of the window's image.
    pub fn texture_transform(&self) -> ([f64; 2], [f64; 2]) {
        let axis = |k: usize| {
            let (n, w) = (f64::from(self.map[k]), f64::from(self.size[k].max(1)));
            (-f64::from(self.corner[k]) / w, n / w)
        };
        let ((ou, su), (ov, sv)) = (axis(0), axis(1));
        ([ou, ov], [su, sv])
    }
}

/// Where each texel of a window of a map lies on a mesh: the triangle whose (u, v) hold its
/// centre and the barycentrics there, so the frame a renderer interpolates at that texel is
/// known. Texel `(x, y)` of the map (row 0 on top) is centred at `u = (x + 0.5) / width`,
/// `v = 1 - (y + 0.5) / height`, as [`Terrain::normal_rows`] lays them out.
pub struct MeshFrame<'a> {
    mesh: &'a TriMesh,
    normals: &'a [Vec3],
    tangents: &'a [Vec4],
    window: TexelWindow,
    /// Per texel of the window, row by row: the triangle (`u32::MAX`: none) and barycentrics
    /// of corners 1, 2.
    texels: Vec<(u32, Vec2)>,
    /// Texels whose centre no triangle holds (before they were filled).
    uncovered: usize,
}

impl<'a> MeshFrame<'a> {
    /// What locating one texel holds, for memory estimates.
    pub const BYTES_PER_TEXEL: u64 = std::mem::size_of::<(u32, Vec2)>() as u64;

    /// Locates every texel centre of `window` on `mesh` (a terrain mesh, flat in its UVs):
    /// each triangle is rasterized in texel space, edge functions in double precision, and a
    /// centre on an edge both triangles claim goes to the first, so the result is the same
    /// whatever runs it. A centre no triangle holds (a tile's window reaches a texel past its
    /// triangles, which a bilinear lookup at their edge reads) takes the triangle of the
    /// nearest texel that has one, breadth first: next to it, the point of that triangle
    /// nearest its centre, whose frame is the one the renderer has at the edge the lookup is
    /// made from (continuing the frame past the edge instead turns it wildly past a thin
    /// triangle); farther out, that texel's point.
    pub fn new(
        mesh: &'a TriMesh,
        normals: &'a [Vec3],
        tangents: &'a [Vec4],
        window: TexelWindow,
    ) -> Self {
        let uvs = mesh.uvs.as_deref().expect("terrain meshes carry UVs");
        let ([width, height], [cx, cy]) = (window.size, window.corner);
        let mut texels = vec![(u32::MAX, Vec2::ZERO); width as usize * height as usize];
        // In the window's texel coordinates: texel (x, y)'s centre at (x, y).
        let to_texel = |uv: Vec2| {
            DVec2::new(
                f64::from(uv.x) * f64::from(window.map[0]) - 0.5 - f64::from(cx),
                (1.0 - f64::from(uv.y)) * f64::from(window.map[1]) - 0.5 - f64::from(cy),
            )
        };
        let corners = |triangle: &[u32; 3]| triangle.map(|v| to_texel(uvs[v as usize]));
        for (index, triangle) in mesh.triangles.iter().enumerate() {
            let [a, b, c] = corners(triangle);
            if (b - a).perp_dot(c - a) == 0.0 {
                continue;
            }
            let (lo, hi) = (a.min(b).min(c), a.max(b).max(c));
            let (x0, y0) = (lo.x.ceil().max(0.0) as i64, lo.y.ceil().max(0.0) as i64);
            let x1 = (hi.x.floor() as i64).min(i64::from(width) - 1);
            let y1 = (hi.y.floor() as i64).min(i64::from(height) - 1);
            for y in y0..=y1 {
                for x in x0..=x1 {
                    let [wa, wb, wc] = barycentrics([a, b, c], DVec2::new(x as f64, y as f64));
                    let slot = &mut texels[y as usize * width as usize + x as usize];
                    if wa >= 0.0 && wb >= 0.0 && wc >= 0.0 && slot.0 == u32::MAX {
                        *slot = (index as u32, Vec2::new(wb as f32, wc as f32));
                    }
                }
            }
        }
        let uncovered = texels.iter().filter(|t| t.0 == u32::MAX).count();
        if uncovered > 0 {
            let covered: Vec<bool> = texels.iter().map(|t| t.0 != u32::MAX).collect();
            let mut queue: std::collections::VecDeque<usize> =
                (0..texels.len()).filter(|&i| covered[i]).collect();
            let (w, h) = (width as usize, height as usize);
            while let Some(i) = queue.pop_front() {
                let (x, y) = (i % w, i / w);
                let next = [
                    (x > 0).then(|| i - 1),
                    (x + 1 < w).then(|| i + 1),
                    (y > 0).then(|| i - w),
                    (y + 1 < h).then(|| i + w),
                ];
                for j in next.into_iter().flatten() {
                    if texels[j].0 != u32::MAX {
                        continue;
                    }
                    let (triangle, point) = texels[i];
                    texels[j] = if covered[i] {
                        let at = DVec2::new((j % w) as f64, (j / w) as f64);
                        let [_, wb, wc] =
                            nearest_on_triangle(corners(&mesh.triangles[triangle as usize]), at);
                        (triangle, Vec2::new(wb as f32, wc as f32))
                    } else {
                        (triangle, point)
                    };
                    queue.push_back(j);
                }
            }
        }
        Self {
            mesh,
            normals,
            tangents,
            window,
            texels,
            uncovered,
        }
    }

    /// World normal `target` of texel `index` (row-major in the window) in the frame a
    /// renderer builds there from the vertices' normals and tangents, interpolated unnormalized
    /// (as Cycles' normal map node does): the unit `c` with `c.x T + c.y B + c.z N` along
    /// `target`, where `B = w cross(N, T)`. A texel with no triangle keeps `(0, 0, 1)`.
    pub fn to_mesh_frame(&self, index: usize, target: Vec3) -> Vec3 {
        let (triangle, Vec2 { x: u, y: v }) = self.texels[index];
        if triangle == u32::MAX {
            return Vec3::Z;
        }
        let corners = self.mesh.triangles[triangle as usize].map(|v| v as usize);
        let weights = [1.0 - u - v, u, v];
        let mix = |value: &dyn Fn(usize) -> Vec3| {
            (corners.iter().zip(weights)).fold(Vec3::ZERO, |sum, (&c, w)| sum + value(c) * w)
        };
        let normal = mix(&|c| self.normals[c]);
        let tangent = mix(&|c| self.tangents[c].truncate());
        let handedness = self.tangents[corners[0]].w;
        let frame = Mat3::from_cols(tangent, normal.cross(tangent) * handedness, normal);
        if frame.determinant().abs() < 1e-12 {
            return Vec3::Z;
        }
        (frame.inverse() * target)
            .try_normalize()
            .unwrap_or(Vec3::Z)
    }

    /// The window it locates.
    pub fn window(&self) -> TexelWindow {
        self.window
    }

    /// Texels whose centre no triangle holds (none on a mesh that covers the terrain's UV
    /// square); they took their nearest located texel's triangle.
    pub fn uncovered(&self) -> usize {
        self.uncovered
    }
}

/// The barycentric weights of the point of triangle `[a, b, c]` nearest `p`.
fn nearest_on_triangle([a, b, c]: [DVec2; 3], p: DVec2) -> [f64; 3] {
    let inside = barycentrics([a, b, c], p);
    if inside.iter().all(|&w| w >= 0.0) {
        return inside;
    }
    // On the nearest edge: the point at `t` from its first corner to its second.
    let on_edge = |from: DVec2, to: DVec2| {
        let d = to - from;
        let t = ((p - from).dot(d) / d.length_squared().max(f64::MIN_POSITIVE)).clamp(0.0, 1.0);
        (p.distance_squared(from + d * t), t)
    };
    let [(ab, s), (bc, t), (ca, u)] = [on_edge(a, b), on_edge(b, c), on_edge(c, a)];
    if ab <= bc && ab <= ca {
        [1.0 - s, s, 0.0]
    } else if bc <= ca {
        [0.0, 1.0 - t, t]
    } else {
        [u, 0.0, 1.0 - u]
    }
}

/// The barycentric weights of `p` in triangle `[a, b, c]` (outside it, some negative).
fn barycentrics([a, b, c]: [DVec2; 3], p: DVec2) -> [f64; 3] {
    let area = (b - a).perp_dot(c - a);
    [
        (c - b).perp_dot(p - b) / area,
        (a - c).perp_dot(p - c) / area,
        (b - a).perp_dot(p - a) / area,
    ]
}

impl std::fmt::Debug for MeshFrame<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let [width, height] = self.window.size;
        write!(f, "MeshFrame({width} x {height} texels, ")?;
        write!(f, "{} triangles)", self.mesh.triangles.len())
    }
}

impl Terrain {
    /// Rows `first..` of `frame`'s window of the terrain's normal map (as many as `rows`
    /// holds, the window's width each) in `frame`'s mesh frame, unit vectors.
    pub fn mesh_frame_rows(&self, frame: &MeshFrame, first: u32, rows: &mut [Vec3]) {
        let window = frame.window;
        let corner = [window.corner[0], window.corner[1] + first];
        self.normal_window_rows(window.map, corner, window.size[0], rows);
        let start = first as usize * window.size[0] as usize;
        for (i, n) in rows.iter_mut().enumerate() {
            *n = frame.to_mesh_frame(start + i, *n);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::terrain::{Meshing, Partition};

    /// A bumpy terrain of `n x n` samples over 4 x 4 world units, heights up to 1.
    fn bumpy(n: u32) -> Terrain {
        Terrain::square_for_tests(n, |x, y| {
            let (x, y) = (x / n as f32, y / n as f32);
            0.5 + 0.3 * (7.0 * x).sin() * (5.0 * y).cos() + 0.2 * (13.0 * (x + y)).sin()
        })
    }

    /// Reading the map back as a renderer does (the mesh's normal and tangent interpolated at
    /// the texel, the map's vector taken in that frame) gives the surface's normal, on a coarse
    /// mesh whose own normals are far from it, to within 8-bit quantization.
    #[test]
    fn the_map_read_in_the_meshs_frame_gives_the_surfaces_normal() {
        let terrain = bumpy(33);
        let partition = Partition::leaf_grid([1, 1]);
        let scheme = crate::subdiv::Scheme::Sqrt3;
        let mesh = (Meshing::Levels {
            scheme,
            levels: vec![2],
        })
        .build_tile(&terrain, &partition, &[0])
        .unwrap();
        let tangents = vertex_tangents(&mesh.mesh, &mesh.normals);
        for (t, n) in tangents.iter().zip(&mesh.normals) {
            assert!(t.truncate().dot(*n).abs() < 1e-5, "{t} at {n}");
            assert_eq!(t.w, tangents[0].w, "one handedness over a height field");
        }
        let [w, h] = [48, 40];
        let frame = MeshFrame::new(
            &mesh.mesh,
            &mesh.normals,
            &tangents,
            TexelWindow::whole([w, h]),
        );
        assert_eq!(frame.uncovered(), 0);
        let mut in_frame = vec![Vec3::ZERO; (w * h) as usize];
        terrain.mesh_frame_rows(&frame, 0, &mut in_frame);
        let mut truth = vec![Vec3::ZERO; (w * h) as usize];
        terrain.normal_rows(w, h, 0, &mut truth);
        let (mut worst, mut flat_worst) = (0.0f32, 0.0f32);
        for (i, (&c, &want)) in in_frame.iter().zip(&truth).enumerate() {
            let quantized = c.map(|x| ((x * 0.5 + 0.5) * 255.0).round() / 255.0 * 2.0 - 1.0);
            let (triangle, bary) = frame.texels[i];
            let corners = mesh.mesh.triangles[triangle as usize].map(|v| v as usize);
            let weights = [1.0 - bary.x - bary.y, bary.x, bary.y];
            let at = |f: &dyn Fn(usize) -> Vec3| {
                (corners.iter().zip(weights)).fold(Vec3::ZERO, |s, (&k, w)| s + f(k) * w)
            };
            let n = at(&|k| mesh.normals[k]);
            let t = at(&|k| tangents[k].truncate());
            let b = n.cross(t) * tangents[corners[0]].w;
            let read = (t * quantized.x + b * quantized.y + n * quantized.z).normalize();
            worst = worst.max(read.angle_between(want).to_degrees());
            flat_worst = flat_worst.max(n.normalize().angle_between(want).to_degrees());
        }
        assert!(worst < 0.8, "read back {worst} degrees off");
        assert!(
            flat_worst > 5.0,
            "the mesh's own normals are {flat_worst} off: too fine a test"
        );
    }

    /// Every texel centre lands in exactly one triangle, whichever order the mesh lists them:
    /// texels on shared edges go to one, none falls between.
    #[test]
    fn every_texel_centre_lies_on_the_mesh() {
        let terrain = bumpy(17);
        let mesh = Meshing::TexelGrid { cells_per_texel: 1 }
            .build_tile(&terrain, &Partition::leaf_grid([1, 1]), &[0])
            .unwrap();
        let tangents = vertex_tangents(&mesh.mesh, &mesh.normals);
        // 32 x 32 texels over 16 x 16 cells: many centres on the cells' edges and diagonals.
        for size in [[32, 32], [16, 16], [7, 5]] {
            let frame = MeshFrame::new(
                &mesh.mesh,
                &mesh.normals,
                &tangents,
                TexelWindow::whole(size),
            );
            assert_eq!(frame.uncovered(), 0, "{size:?}");
        }
    }

    /// A tile's window holds every texel a bilinear lookup on its triangles reads, and the
    /// transform takes the whole map's texel centres to the window's.
    #[test]
    fn a_window_holds_what_its_triangles_read() {
        let map = [40, 24];
        let uvs = [
            Vec2::new(0.26, 0.1),
            Vec2::new(0.5, 0.49),
            Vec2::new(0.3, 0.2),
        ];
        let w = TexelWindow::around(map, &uvs);
        // u from 0.26 (centre coordinate 9.9: texels 9, 10) to 0.5 (19.5: 19, 20); v from 0.49
        // (row coordinate 11.74: rows 11, 12) down to 0.1 (21.1: 21, 22).
        assert_eq!((w.corner, w.size), ([9, 11], [12, 12]));
        let (offset, scale) = w.texture_transform();
        for (x, y) in [(9u32, 11u32), (20, 22), (14, 17)] {
            let s = (f64::from(x) + 0.5) / 40.0;
            let t = (f64::from(y) + 0.5) / 24.0;
            let local = [s * scale[0] + offset[0], t * scale[1] + offset[1]];
            let want = [
                (f64::from(x - 9) + 0.5) / 12.0,
                (f64::from(y - 11) + 0.5) / 12.0,
            ];
            assert!((local[0] - want[0]).abs() < 1e-12 && (local[1] - want[1]).abs() < 1e-12);
        }
        let whole = TexelWindow::around(map, &[Vec2::ZERO, Vec2::ONE]);
        assert!(whole.is_whole(), "{whole:?}");
    }

    /// On one tile of a mesh, its window's map read back as a renderer does at points of its
    /// triangles (a bilinear lookup, near the tile's edge of texels past its triangles, filled
    /// from the nearest ones) is as near the surface's normal (the world-space map's same
    /// lookup) as the whole mesh's map read on the whole mesh: the filled texels continue the
    /// tile's frame, and the tile's own tangents at its border (its side's triangles only) cost
    /// nothing measurable.
    #[test]
    fn a_tiles_window_reads_as_the_whole_map_does() {
        let terrain = bumpy(33);
        let partition = Partition::leaf_grid([2, 2]);
        let meshing = Meshing::Levels {
            scheme: crate::subdiv::Scheme::Sqrt3,
            levels: vec![3; 4],
        };
        let map = [64, 48];
        let (whole, tile) = ([0, 1, 2, 3], [1]);
        let [whole, tile] = [&whole[..], &tile[..]].map(|regions| {
            let mesh = meshing.build_tile(&terrain, &partition, regions).unwrap();
            let tangents = vertex_tangents(&mesh.mesh, &mesh.normals);
            (mesh, tangents)
        });
        let read = |(mesh, tangents): &(crate::terrain::TerrainMesh, Vec<Vec4>)| {
            let uvs = mesh.mesh.uvs.as_deref().unwrap();
            let window = TexelWindow::around(map, uvs);
            let frame = MeshFrame::new(&mesh.mesh, &mesh.normals, tangents, window);
            let [w, h] = window.size;
            let mut texels = vec![Vec3::ZERO; (w * h) as usize];
            terrain.mesh_frame_rows(&frame, 0, &mut texels);
            (window, frame.uncovered(), texels)
        };
        let (tile_window, uncovered, tile_map) = read(&tile);
        let mut world = vec![Vec3::ZERO; map.iter().product::<u32>() as usize];
        terrain.normal_rows(map[0], map[1], 0, &mut world);
        let (whole_window, _, whole_map) = read(&whole);
        assert!(whole_window.is_whole());
        assert!(tile_window.texels() < 64 * 48 / 3, "{tile_window:?}");
        assert!(uncovered > 0, "no texel past the tile's triangles");
        // Bilinear, clamped to the edge as the glTF's sampler is (at the map's edge the
        // window's edge is the map's).
        let bilinear = |texels: &[Vec3], window: TexelWindow, uv: Vec2| {
            let [w, h] = window.size.map(|n| n as usize);
            let x = uv.x * map[0] as f32 - 0.5 - window.corner[0] as f32;
            let y = (1.0 - uv.y) * map[1] as f32 - 0.5 - window.corner[1] as f32;
            let (x0, y0) = (x.floor(), y.floor());
            let (fx, fy) = (x - x0, y - y0);
            let at = |dx: f32, dy: f32| {
                let i = ((x0 + dx).max(0.0) as usize).min(w - 1);
                let j = ((y0 + dy).max(0.0) as usize).min(h - 1);
                texels[j * w + i]
            };
            (at(0.0, 0.0) * (1.0 - fx) + at(1.0, 0.0) * fx) * (1.0 - fy)
                + (at(0.0, 1.0) * (1.0 - fx) + at(1.0, 1.0) * fx) * fy
        };
        // The tile's triangles are the whole mesh's: found by their UVs.
        let key = |uvs: [Vec2; 3]| uvs.map(|uv| uv.to_array().map(f32::to_bits));
        let corners = |(mesh, _): &(crate::terrain::TerrainMesh, Vec<Vec4>), t: usize| {
            let uvs = mesh.mesh.uvs.as_deref().unwrap();
            mesh.mesh.triangles[t].map(|v| uvs[v as usize])
        };
        let in_whole: std::collections::HashMap<_, usize> = (0..whole.0.mesh.triangles.len())
            .map(|t| (key(corners(&whole, t)), t))
            .collect();
        let shade = |(mesh, tangents): &(crate::terrain::TerrainMesh, Vec<Vec4>),
                     t: usize,
                     weights: [f32; 3],
                     m: Vec3| {
            let c = mesh.mesh.triangles[t].map(|v| v as usize);
            let mix = |f: &dyn Fn(usize) -> Vec3| {
                (c.iter().zip(weights)).fold(Vec3::ZERO, |s, (&k, w)| s + f(k) * w)
            };
            let n = mix(&|k| mesh.normals[k]);
            let tangent = mix(&|k| tangents[k].truncate());
            let b = n.cross(tangent) * tangents[c[0]].w;
            (tangent * m.x + b * m.y + n * m.z).normalize()
        };
        let (mut errors, mut points) = ([0.0f32; 2], [0.0f32; 2]);
        let mut count = 0;
        for t in 0..tile.0.mesh.triangles.len() {
            let uvs = corners(&tile, t);
            let w = in_whole[&key(uvs)];
            // Near each corner and edge as well as inside.
            for [a, b] in [
                [0.02, 0.02],
                [0.96, 0.02],
                [0.02, 0.96],
                [0.49, 0.49],
                [0.33, 0.33],
            ] {
                let weights = [1.0 - a - b, a, b];
                let uv = (uvs.iter().zip(weights)).fold(Vec2::ZERO, |s, (&p, k)| s + p * k);
                let mine = shade(&tile, t, weights, bilinear(&tile_map, tile_window, uv));
                let theirs = shade(&whole, w, weights, bilinear(&whole_map, whole_window, uv));
                let truth = bilinear(&world, whole_window, uv).normalize();
                for (k, read) in [mine, theirs].into_iter().enumerate() {
                    let off = read.angle_between(truth).to_degrees();
                    errors[k] = errors[k].max(off);
                    points[k] += off;
                }
                count += 1;
            }
        }
        assert!(count > 100, "{count} points");
        let [tile_worst, whole_worst] = errors;
        assert!(
            tile_worst <= whole_worst * 1.05,
            "the tile's map {tile_worst} degrees off at worst, the whole's {whole_worst}"
        );
        let [tile_mean, whole_mean] = points.map(|sum| sum / count as f32);
        assert!(
            tile_mean <= whole_mean * 1.05,
            "the tile's map {tile_mean} degrees off on average, the whole's {whole_mean}"
        );
    }
}
