//! The draw list: every object of a scene as one flat triangle soup in world space.
//!
//! Triangles are expanded (three vertices each, no index buffer) so that per-triangle data
//! (object, terrain region) rides along as flat vertex attributes, identical for both backends.

use crate::scene::{Geometry, Scene};
use bytemuck::{Pod, Zeroable};
use glam::Vec2;

/// One corner of a prepass triangle. `uv` is already transformed by the material's
/// `uv_transform`, so its screen-space derivatives are those every texture lookup sees.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct Vertex {
    /// World position.
    pub position: [f32; 3],
    /// UV after the material's transform.
    pub uv: [f32; 2],
    /// Object index + 1 (0 marks "no object" in the id target).
    pub object: u32,
    /// Terrain region index; 0 for meshes.
    pub region: u32,
}

impl Vertex {
    const ATTRIBUTES: [wgpu::VertexAttribute; 4] =
        wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x2, 2 => Uint32, 3 => Uint32];

    /// The GPU layout of this struct: locations 0-3 are position, uv, object, region. Every
    /// pipeline that draws a [`DrawList`] uses it (shaders may ignore the trailing ids).
    pub fn buffer_layout() -> wgpu::VertexBufferLayout<'static> {
        wgpu::VertexBufferLayout {
            array_stride: std::mem::size_of::<Vertex>() as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &Self::ATTRIBUTES,
        }
    }
}

/// A world-space bounding box: lowest and highest corner.
pub type Bounds = (glam::Vec3, glam::Vec3);

/// Where a clip-space point lands on a `size` raster, in pixels: x right, y down, pixel (x, y)
/// spanning [x, x + 1) x [y, y + 1), as wgpu's viewport transform puts it. The CPU rasterizer and
/// the sub-pixel check both place triangles with it, so they agree on what a pixel covers.
pub fn clip_to_pixels(clip: glam::Vec4, size: [u32; 2]) -> Vec2 {
    let ndc = clip.truncate() / clip.w;
    Vec2::new(
        (ndc.x * 0.5 + 0.5) * size[0] as f32,
        (0.5 - ndc.y * 0.5) * size[1] as f32,
    )
}

/// Opaque objects come first and transparent ones after them, so that the two passes (see
/// [`super::Backend::run`]) draw two contiguous ranges.
#[derive(Debug, Clone, Default)]
pub struct DrawList {
    /// Three per triangle.
    pub vertices: Vec<Vertex>,
    /// Vertices of opaque objects: `vertices[..opaque]`; the rest are transparent.
    pub opaque: usize,
}

impl DrawList {
    /// Every object's triangles, opaque first, then transparent.
    pub fn from_scene(scene: &Scene) -> Self {
        let mut list = Self::default();
        for transparent in [false, true] {
            for (index, object) in scene.objects.iter().enumerate() {
                if scene.materials[object.material].transparent == transparent {
                    list.push_object(scene, index);
                }
            }
            if !transparent {
                list.opaque = list.vertices.len();
            }
        }
        list
    }

    fn push_object(&mut self, scene: &Scene, index: usize) {
        let object = &scene.objects[index];
        let uv_of = scene.materials[object.material].uv_transform.mapper();
        let id = index as u32 + 1;
        let proxy;
        let (mesh, regions) = match &object.geometry {
            Geometry::Mesh(m) => (m, None),
            Geometry::Terrain(t) => {
                proxy = t.proxy_mesh();
                (&proxy.0, Some(&proxy.1))
            }
        };
        self.vertices.reserve(mesh.triangles.len() * 3);
        for (t, tri) in mesh.triangles.iter().enumerate() {
            let region = regions.map_or(0, |r| r[t]);
            for &v in tri {
                let uv = mesh
                    .uvs
                    .as_ref()
                    .map_or(Vec2::ZERO, |uvs| uv_of(uvs[v as usize]));
                self.vertices.push(Vertex {
                    position: mesh.positions[v as usize].to_array(),
                    uv: uv.to_array(),
                    object: id,
                    region,
                });
            }
        }
    }

    /// Triangles in the list.
    pub fn triangle_count(&self) -> usize {
        self.vertices.len() / 3
    }

    /// Per object (scene order), per region (one for a mesh), the world-space bounding box of
    /// its drawn triangles.
    pub fn region_bounds(&self, scene: &Scene) -> Vec<Vec<Option<Bounds>>> {
        let mut bounds: Vec<Vec<Option<Bounds>>> = scene
            .objects
            .iter()
            .map(|o| vec![None; o.leaf_count()])
            .collect();
        for v in &self.vertices {
            let p = glam::Vec3::from(v.position);
            let b = &mut bounds[v.object as usize - 1][v.region as usize];
            *b = Some(b.map_or((p, p), |(lo, hi)| (lo.min(p), hi.max(p))));
        }
        bounds
    }

    /// The opaque objects' vertices (three per triangle).
    pub fn opaque_vertices(&self) -> &[Vertex] {
        &self.vertices[..self.opaque]
    }

    /// The transparent objects' vertices (three per triangle).
    pub fn transparent_vertices(&self) -> &[Vertex] {
        &self.vertices[self.opaque..]
    }
}
