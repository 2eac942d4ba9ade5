//! The scene as ray tracers see it: every object's triangles in world space, their shading
//! attributes, and an `obvhs` CWBVH over all of them. The evaluation renderer builds it with
//! baked terrain meshes; the prepass's reflection tracing with the terrain proxies it rasterizes.

use super::watertight::WatertightRay;
use crate::mesh::{area_weighted_normals, TriMesh};
use crate::scene::{Geometry, Scene};
use crate::terrain::TerrainMesh;
use anyhow::{bail, Result};
use glam::{Vec2, Vec3, Vec3A};
use obvhs::aabb::Aabb;
use obvhs::cwbvh::builder::{build_cwbvh, build_cwbvh_from_tris};
use obvhs::cwbvh::CwBvh;
use obvhs::ray::{Ray, RayHit};
use obvhs::triangle::Triangle;
use obvhs::BvhBuildParams;

/// Per-triangle data the shader needs, computed once.
#[derive(Debug, Clone, Copy)]
pub struct TriangleShading {
    /// Scene index of the object.
    pub object: u32,
    /// Terrain region (0 for meshes and for baked terrain, whose regions nobody asks for).
    pub region: u32,
    /// Unit geometric normal (counter-clockwise winding).
    pub normal: Vec3,
    /// Unit shading normals at the corners.
    pub corner_normals: [Vec3; 3],
    /// UVs after the material's transform.
    pub uvs: [Vec2; 3],
    /// `0.5 log2(uv area / world area)`: the ray-cone LOD of a unit-size texture at unit
    /// footprint (Akenine-Moller et al. 2019); `-inf` for degenerate UVs (finest level).
    pub lod_bias: f32,
    /// World-space gradients of u and v in the triangle's plane, for bump mapping.
    pub grad_u: Vec3,
    /// See `grad_u`.
    pub grad_v: Vec3,
    /// Signed curvature the corner normals describe, per world unit: the mean over the edges of
    /// `(n_j - n_i) . (p_j - p_i) / |p_j - p_i|^2`, which is `1/R` on a sphere of radius `R`
    /// with outward normals, 0 where the normals agree (flat mirrors), negative where they
    /// converge. A mirror widens a ray cone by twice the normal's turn across its footprint.
    pub curvature: f32,
}

/// Every object's world-space triangles with their shading data, in an obvhs CWBVH. Indexed:
/// a vertex's position, normal and UV are stored once, a triangle is three indices (the
/// demo's 4.5 M-triangle reference: 30 bytes a triangle, where corners and shading inputs per
/// triangle took 116, 0.5 GB of its peak); a hit gathers its corners, and computes its shading
/// in a few dozen operations, the same bits every time.
pub struct SceneGeometry {
    /// World-space vertices of every object, one after the other.
    positions: Vec<Vec3>,
    /// Their shading normals.
    normals: Vec<Vec3>,
    /// Their UVs after their material's transform (zero without UVs).
    uvs: Vec<Vec2>,
    /// Each triangle's corners, indices into the vertex arrays.
    triangles: Vec<[u32; 3]>,
    /// `(first triangle, object)` of every object with triangles, in triangle order.
    object_starts: Vec<(u32, u32)>,
    /// Each triangle's terrain region, where anybody asks for them (the prepass's proxies).
    regions: Option<Vec<u32>>,
    /// Consecutive triangles per BVH primitive ([`super::triangles_per_cluster`]).
    cluster: usize,
    bvh: CwBvh,
}

/// A ray's closest hit: distance, triangle, and barycentrics of corners 1 and 2.
#[derive(Debug, Clone, Copy)]
pub struct Hit {
    /// Distance along the ray (unit direction).
    pub t: f32,
    /// Index of the triangle hit.
    pub triangle: usize,
    /// Barycentric coordinates of corners 1 and 2.
    pub barycentric: Vec2,
}

impl Hit {
    /// Interpolates a per-corner attribute at the hit.
    pub fn interpolate<T>(&self, corners: [T; 3]) -> T
    where
        T: std::ops::Mul<f32, Output = T> + std::ops::Add<Output = T>,
    {
        interpolate(self.barycentric, corners)
    }
}

/// A per-corner attribute at barycentrics `(u, v)` of corners 1 and 2 (extrapolated outside).
pub fn interpolate<T>(Vec2 { x: u, y: v }: Vec2, [a, b, c]: [T; 3]) -> T
where
    T: std::ops::Mul<f32, Output = T> + std::ops::Add<Output = T>,
{
    a * (1.0 - u - v) + b * u + c * v
}

impl SceneGeometry {
    /// Flattens `scene`; terrain objects take their mesh from `terrain_meshes[object]`, which
    /// must be `Some` for each of them (the compare loop bakes one per point).
    pub fn build(scene: &Scene, terrain_meshes: &[Option<&TerrainMesh>]) -> Result<Self> {
        Self::flatten(
            scene,
            BvhBuildParams::medium_build(),
            super::triangles_per_cluster,
            |index, object| match (&object.geometry, terrain_meshes.get(index)) {
                (Geometry::Mesh(mesh), _) => Ok(ObjectTriangles::mesh(mesh)),
                (Geometry::Terrain(_), Some(Some(baked))) => Ok(ObjectTriangles {
                    mesh: std::borrow::Cow::Borrowed(&baked.mesh),
                    normals: std::borrow::Cow::Borrowed(&baked.normals),
                    regions: None,
                }),
                (Geometry::Terrain(_), _) => {
                    bail!("terrain {:?} has no baked mesh to render", object.name)
                }
            },
        )
    }

    /// Flattens `scene` as the prepass draws it: terrain as its proxy mesh, with regions. The
    /// BVH is built for speed: the prepass traces far fewer rays than the renderer, and the
    /// build dominates (on the demo, 31k triangles: medium build 22-29 ms, very fast 18 ms, for
    /// 8 ms of tracing).
    pub fn prepass_proxy(scene: &Scene) -> Self {
        Self::prepass_proxy_clustered(scene, super::triangles_per_cluster)
    }

    fn prepass_proxy_clustered(scene: &Scene, cluster_of: fn(usize) -> usize) -> Self {
        Self::flatten(
            scene,
            BvhBuildParams::very_fast_build(),
            cluster_of,
            |_, object| {
                Ok(match &object.geometry {
                    Geometry::Mesh(mesh) => ObjectTriangles::mesh(mesh),
                    Geometry::Terrain(terrain) => {
                        let (mesh, regions) = terrain.proxy_mesh();
                        ObjectTriangles {
                            normals: std::borrow::Cow::Owned(area_weighted_normals(
                                &mesh.positions,
                                &mesh.triangles,
                            )),
                            mesh: std::borrow::Cow::Owned(mesh),
                            regions: Some(regions),
                        }
                    }
                })
            },
        )
        .expect("proxies always exist")
    }

    /// `cluster_of` gives the triangles per BVH primitive for a scene of that many
    /// ([`super::triangles_per_cluster`]).
    fn flatten<'s>(
        scene: &'s Scene,
        params: BvhBuildParams,
        cluster_of: fn(usize) -> usize,
        triangles_of: impl Fn(usize, &'s crate::scene::Object) -> Result<ObjectTriangles<'s>>,
    ) -> Result<Self> {
        let objects = (scene.objects.iter().enumerate())
            .map(|(index, object)| triangles_of(index, object))
            .collect::<Result<Vec<_>>>()?;
        // Sized once: growing by doubling held up to 1.5x the final arrays at each reallocation.
        let vertices: usize = objects.iter().map(|o| o.mesh.positions.len()).sum();
        let count: usize = objects.iter().map(|o| o.mesh.triangles.len()).sum();
        if u32::try_from(vertices.max(count)).is_err() {
            bail!("{vertices} vertices and {count} triangles: more than a tracer's 32-bit indices");
        }
        let with_regions = objects.iter().any(|o| o.regions.is_some());
        let mut geometry = Self {
            positions: Vec::with_capacity(vertices),
            normals: Vec::with_capacity(vertices),
            uvs: Vec::with_capacity(vertices),
            triangles: Vec::with_capacity(count),
            object_starts: Vec::new(),
            regions: with_regions.then(|| Vec::with_capacity(count)),
            cluster: cluster_of(count),
            bvh: CwBvh::default(),
        };
        for ((index, object), made) in scene.objects.iter().enumerate().zip(objects) {
            let uv_of = scene.materials[object.material].uv_transform.mapper();
            let ObjectTriangles {
                mesh,
                normals,
                regions,
            } = made;
            if mesh.triangles.is_empty() {
                continue;
            }
            let first = geometry.positions.len() as u32;
            geometry.positions.extend_from_slice(&mesh.positions);
            geometry.normals.extend_from_slice(&normals);
            match &mesh.uvs {
                Some(uvs) => geometry.uvs.extend(uvs.iter().map(|&uv| uv_of(uv))),
                None => (geometry.uvs).resize(geometry.positions.len(), Vec2::ZERO),
            }
            (geometry.object_starts).push((geometry.triangles.len() as u32, index as u32));
            // Clusters are consecutive triangles: each object's in an order that keeps them
            // compact. A triangle's index is the tracer's own; nothing outside maps it back.
            let order = (geometry.cluster > 1)
                .then(|| super::cluster_order(&mesh.positions, &mesh.triangles));
            let source = |i: usize| order.as_ref().map_or(i, |o| o[i] as usize);
            let count = mesh.triangles.len();
            (geometry.triangles)
                .extend((0..count).map(|i| mesh.triangles[source(i)].map(|v| first + v)));
            if let Some(all) = geometry.regions.as_mut() {
                match regions {
                    Some(regions) => all.extend((0..count).map(|i| regions[source(i)])),
                    None => all.resize(geometry.triangles.len(), 0),
                }
            }
        }
        geometry.bvh = cluster_bvh(&geometry, params);
        Ok(geometry)
    }

    /// Triangles in the scene.
    pub fn triangle_count(&self) -> usize {
        self.triangles.len()
    }

    /// The corners of a triangle, world space.
    pub fn triangle(&self, triangle: usize) -> [Vec3; 3] {
        self.triangles[triangle].map(|v| self.positions[v as usize])
    }

    /// The shading data of `triangle`.
    pub fn shading(&self, triangle: usize) -> TriangleShading {
        let corners = self.triangles[triangle];
        let at = self
            .object_starts
            .partition_point(|&(first, _)| first as usize <= triangle);
        let object = self.object_starts[at - 1].1;
        TriangleShading {
            region: self.regions.as_ref().map_or(0, |r| r[triangle]),
            ..triangle_shading(
                object,
                self.triangle(triangle),
                corners.map(|v| self.uvs[v as usize]),
                corners.map(|v| self.normals[v as usize]),
            )
        }
    }

    /// The closest hit along `direction` (unit) from `origin`, beyond `t_min`; watertight, so
    /// no ray slips between two triangles that share an edge.
    pub fn intersect(&self, origin: Vec3, direction: Vec3, t_min: f32) -> Option<Hit> {
        let ray = Ray::new(origin.into(), direction.into(), t_min, f32::INFINITY);
        let exact = WatertightRay::new(origin, direction);
        let mut hit = RayHit::none();
        let (mut barycentric, mut nearest) = (Vec2::ZERO, 0);
        if !self.bvh.ray_traverse(ray, &mut hit, |ray, id| {
            let mut best = f32::INFINITY;
            for triangle in self.cluster_triangles(id) {
                match exact.intersect(self.triangle(triangle), ray.tmin, ray.tmax.min(best)) {
                    Some((t, bary)) if t < ray.tmax && t < best => {
                        (best, barycentric, nearest) = (t, bary, triangle);
                    }
                    _ => {}
                }
            }
            best
        }) {
            return None;
        }
        Some(Hit {
            t: hit.t,
            triangle: nearest,
            barycentric,
        })
    }

    /// Whether anything lies along `direction` from `origin` beyond `t_min` (shadow rays).
    pub fn occluded(&self, origin: Vec3, direction: Vec3, t_min: f32) -> bool {
        let ray = Ray::new(origin.into(), direction.into(), t_min, f32::INFINITY);
        let exact = WatertightRay::new(origin, direction);
        !self.bvh.ray_traverse_miss(ray, |ray, id| {
            (self.cluster_triangles(id))
                .find_map(|t| exact.intersect(self.triangle(t), ray.tmin, ray.tmax))
                .map_or(f32::INFINITY, |(t, _)| t)
        })
    }

    /// The triangles of the BVH's primitive at `id` (an index into its primitive indices).
    fn cluster_triangles(&self, id: usize) -> std::ops::Range<usize> {
        let first = self.bvh.primitive_indices[id] as usize * self.cluster;
        first..(first + self.cluster).min(self.triangles.len())
    }
}

/// A CWBVH over `geometry`'s triangles, each primitive `geometry.cluster` consecutive ones (the
/// last fewer).
fn cluster_bvh(geometry: &SceneGeometry, params: BvhBuildParams) -> CwBvh {
    let corners = |t: usize| geometry.triangle(t).map(Vec3A::from);
    let count = geometry.triangle_count();
    match geometry.cluster {
        1 => {
            let triangles: Vec<Triangle> = (0..count)
                .map(|t| {
                    let [v0, v1, v2] = corners(t);
                    Triangle { v0, v1, v2 }
                })
                .collect();
            build_cwbvh_from_tris(&triangles, params, &mut Default::default())
        }
        cluster => {
            let boxes: Vec<Aabb> = (0..count)
                .step_by(cluster)
                .map(|first| {
                    (first..(first + cluster).min(count))
                        .flat_map(corners)
                        .fold(Aabb::empty(), |mut b, p| {
                            b.extend(p);
                            b
                        })
                })
                .collect();
            build_cwbvh(
                &boxes,
                super::clustered_params(params, cluster),
                &mut Default::default(),
            )
        }
    }
}

/// One object's triangles as [`SceneGeometry::flatten`] takes them.
struct ObjectTriangles<'a> {
    mesh: std::borrow::Cow<'a, TriMesh>,
    normals: std::borrow::Cow<'a, [Vec3]>,
    regions: Option<Vec<u32>>,
}

impl<'a> ObjectTriangles<'a> {
    fn mesh(mesh: &'a TriMesh) -> Self {
        Self {
            normals: std::borrow::Cow::Owned(area_weighted_normals(
                &mesh.positions,
                &mesh.triangles,
            )),
            mesh: std::borrow::Cow::Borrowed(mesh),
            regions: None,
        }
    }
}

fn triangle_shading(
    object: u32,
    p: [Vec3; 3],
    uvs: [Vec2; 3],
    corner_normals: [Vec3; 3],
) -> TriangleShading {
    let (e1, e2) = (p[1] - p[0], p[2] - p[0]);
    let cross = e1.cross(e2);
    let world_area = 0.5 * cross.length();
    let normal = cross.normalize_or_zero();
    let (d1, d2) = (uvs[1] - uvs[0], uvs[2] - uvs[0]);
    let uv_area = 0.5 * d1.perp_dot(d2).abs();
    let lod_bias = if uv_area > 0.0 && world_area > 0.0 {
        0.5 * (uv_area / world_area).log2()
    } else {
        f32::NEG_INFINITY
    };
    // In-plane gradient g of a linear function f with f(e1) = a, f(e2) = b: g = x e1 + y e2 with
    // the Gram system [e1.e1 e1.e2; e1.e2 e2.e2] (x, y) = (a, b).
    let (g11, g12, g22) = (e1.dot(e1), e1.dot(e2), e2.dot(e2));
    let det = g11 * g22 - g12 * g12;
    let gradient = |a: f32, b: f32| {
        if det > f32::EPSILON * g11 * g22 {
            let x = (a * g22 - b * g12) / det;
            let y = (b * g11 - a * g12) / det;
            e1 * x + e2 * y
        } else {
            Vec3::ZERO
        }
    };
    let corner_normals = corner_normals.map(|n| {
        let n = n.normalize_or_zero();
        if n == Vec3::ZERO {
            normal
        } else {
            n
        }
    });
    TriangleShading {
        object,
        region: 0,
        normal,
        corner_normals,
        uvs,
        lod_bias,
        grad_u: gradient(d1.x, d2.x),
        grad_v: gradient(d1.y, d2.y),
        curvature: normal_curvature(p, corner_normals),
    }
}

/// See [`TriangleShading::curvature`]; edges of zero length count as flat.
fn normal_curvature(p: [Vec3; 3], n: [Vec3; 3]) -> f32 {
    let edge = |i: usize, j: usize| {
        let d = p[j] - p[i];
        let length_squared = d.length_squared();
        if length_squared > 0.0 {
            (n[j] - n[i]).dot(d) / length_squared
        } else {
            0.0
        }
    };
    let k = (edge(0, 1) + edge(1, 2) + edge(2, 0)) / 3.0;
    if k.is_finite() {
        k
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The bundled demo scene: terrain, the bunny, a mirror, a sign behind the camera.
    fn demo_scene() -> Scene {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("terrain_fixtures/demo/scene.json");
        crate::scene::load_scene(&path).unwrap()
    }

    #[test]
    fn clustered_triangles_give_the_hits_single_ones_do() {
        let scene = demo_scene();
        let single = SceneGeometry::prepass_proxy(&scene);
        assert_eq!(single.cluster, 1);
        let camera = &scene.cameras[0];
        let rays: Vec<Vec3> = (0..4096)
            .map(|i| {
                let (x, y) = ((i % 64) as f32 / 32.0 - 1.0, (i / 64) as f32 / 32.0 - 1.0);
                let forward = (camera.target - camera.eye).normalize();
                let side = forward.cross(Vec3::Y).normalize();
                (forward + side * x * 0.6 + side.cross(forward) * y * 0.4).normalize()
            })
            .collect();
        // Flattened in the clusters' own order, as a large scene is.
        let clusters: [fn(usize) -> usize; 2] = [|_| 3, |_| 8];
        for cluster_of in clusters {
            let clustered = SceneGeometry::prepass_proxy_clustered(&scene, cluster_of);
            let cluster = clustered.cluster;
            let (mut hits, mut same) = (0, 0);
            for &d in &rays {
                let (a, b) = (
                    single.intersect(camera.eye, d, 0.0),
                    clustered.intersect(camera.eye, d, 0.0),
                );
                assert_eq!(a.map(|h| h.t), b.map(|h| h.t), "{d:?}");
                if let (Some(a), Some(b)) = (a, b) {
                    hits += 1;
                    let (shaded_a, shaded_b) =
                        (single.shading(a.triangle), clustered.shading(b.triangle));
                    same += usize::from(
                        single.triangle(a.triangle) == clustered.triangle(b.triangle)
                            && shaded_a.region == shaded_b.region
                            && a.barycentric == b.barycentric,
                    );
                }
                assert_eq!(
                    single.occluded(camera.eye, d, 0.0),
                    clustered.occluded(camera.eye, d, 0.0)
                );
            }
            // Only a ray through a shared edge may name either triangle.
            assert!(
                hits > 2000 && same * 100 >= hits * 99,
                "{cluster}: {same} of {hits}"
            );
        }
    }

    #[test]
    fn an_indexed_triangle_keeps_its_objects_corners_normals_and_uvs() {
        let scene = demo_scene();
        let geometry = SceneGeometry::prepass_proxy(&scene);
        let mut first = 0;
        for (index, object) in scene.objects.iter().enumerate() {
            let made = match &object.geometry {
                Geometry::Mesh(mesh) => ObjectTriangles::mesh(mesh),
                Geometry::Terrain(terrain) => {
                    let (mesh, regions) = terrain.proxy_mesh();
                    ObjectTriangles {
                        mesh: std::borrow::Cow::Owned(mesh),
                        normals: std::borrow::Cow::Owned(Vec::new()),
                        regions: Some(regions),
                    }
                }
            };
            let uv_of = scene.materials[object.material].uv_transform.mapper();
            let mesh = &made.mesh;
            for (t, corners) in mesh.triangles.iter().enumerate() {
                let shading = geometry.shading(first + t);
                assert_eq!(shading.object, index as u32);
                assert_eq!(shading.region, made.regions.as_ref().map_or(0, |r| r[t]));
                let p = corners.map(|v| mesh.positions[v as usize]);
                assert_eq!(geometry.triangle(first + t), p);
                if let Some(uvs) = &mesh.uvs {
                    assert_eq!(shading.uvs, corners.map(|v| uv_of(uvs[v as usize])));
                }
                if let Geometry::Mesh(_) = object.geometry {
                    let n = corners.map(|v| made.normals[v as usize].normalize_or_zero());
                    for (got, want) in shading.corner_normals.iter().zip(n) {
                        assert!(want == Vec3::ZERO || got.distance(want) < 1e-6);
                    }
                }
            }
            first += mesh.triangles.len();
        }
        assert_eq!(first, geometry.triangle_count());
    }

    /// A small triangle on a sphere of radius `r` around the origin, near the direction `d`,
    /// with the sphere's exact outward normals.
    fn on_sphere(r: f32, d: Vec3, size: f32) -> ([Vec3; 3], [Vec3; 3]) {
        let d = d.normalize();
        let (a, b) = d.any_orthonormal_pair();
        let n = [d, (d + a * size).normalize(), (d + b * size).normalize()];
        (n.map(|n| n * r), n)
    }

    #[test]
    fn curvature_is_one_over_the_radius_and_zero_on_a_plane() {
        for r in [0.5_f32, 2.0, 40.0] {
            for d in [
                Vec3::X,
                Vec3::new(1.0, 2.0, -3.0),
                Vec3::new(-0.3, -1.0, 0.2),
            ] {
                let (p, n) = on_sphere(r, d, 0.05);
                let k = normal_curvature(p, n);
                assert!(
                    (k * r - 1.0).abs() < 1e-3,
                    "r {r}: curvature {k}, want {}",
                    1.0 / r
                );
                // Inward normals (the inside of the sphere is a concave mirror): -1/r.
                let inward = normal_curvature(p, n.map(|n| -n));
                assert!((inward * r + 1.0).abs() < 1e-3, "r {r}: inward {inward}");
            }
        }
        let flat = [Vec3::ZERO, Vec3::X, Vec3::Y];
        assert_eq!(normal_curvature(flat, [Vec3::Z; 3]), 0.0);
        // A degenerate triangle and a zero normal stay finite.
        assert_eq!(normal_curvature([Vec3::ONE; 3], [Vec3::Z; 3]), 0.0);
        assert!(normal_curvature(flat, [Vec3::Z, Vec3::ZERO, Vec3::Z]).is_finite());
    }
}
