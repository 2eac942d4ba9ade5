//! The sweep's work, each piece done once: every distinct set of terrain meshes (by partition
//! and recipe) is built, traced and measured once, and every distinct (meshes, textures) pair is
//! rendered and scored once. Plans often agree (the reflection policies change no terrain, loose
//! targets reach the same levels), and a plan's geometry-only image is uniform's image when their
//! meshes are the same.

use super::report::Reuse;
use crate::eval::{image_error, mse, terrain_error, HausdorffTarget, ImageError, MipTexture};
use crate::eval::{Renderer, Sampling, TerrainError};
use crate::mesh::geometry_bytes;
use crate::scene::{Camera, Geometry, Scene};
use crate::terrain::{Meshing, Partition, TerrainMesh};
use crate::trace::SceneGeometry;
use anyhow::{Context, Result};
use image::RgbImage;
use std::time::Instant;

/// Per object, the partition and recipe its terrain mesh is made from (`None` for a mesh
/// object): a point's terrain, and so the identity of its meshes.
pub(super) type MeshKey = Vec<Option<(Partition, Meshing)>>;

/// What a point's terrain meshes measure, whatever textures it renders with.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct GeometryScores {
    pub geometry_bytes: u64,
    pub triangles: usize,
    /// Largest over terrains.
    pub hausdorff: f64,
    /// Largest of each field over terrains.
    pub terrain: TerrainError,
}

/// One distinct set of terrain meshes: built and measured (its tracer's geometry is the
/// sweep's live one while it is the latest, [`Sweep::render`]).
pub(super) struct BuiltMeshes {
    key: MeshKey,
    /// Time to build the meshes, when they were built.
    pub ms: f64,
    pub scores: GeometryScores,
}

/// One distinct (meshes, textures) pair, rendered and measured against the reference.
pub(super) struct Rendered {
    meshes: usize,
    texture_sizes: Vec<[u32; 2]>,
    pub image: RgbImage,
    /// Its mean squared error, found when it is rendered.
    pub mse: f64,
    /// Its full scores and FLIP's error map, found when a point first shows it
    /// ([`Sweep::scored`]): a plan's geometry-only image is read for its MSE alone, and FLIP
    /// was 16 % of the demo's time.
    scored: Option<Scored>,
    /// Time of the pass that rendered it (with another set, [`Sweep::render`]), when it was
    /// rendered.
    pub ms: f64,
}

/// An image's scores against the reference.
pub(super) struct Scored {
    pub error: ImageError,
    /// FLIP's error map.
    pub difference: RgbImage,
}

/// Measures configurations against the reference, building and rendering each only once.
pub(super) struct Sweep<'a> {
    scene: &'a Scene,
    camera: &'a Camera,
    /// How every image is rendered ([`Renderer::render`]).
    sampling: Sampling,
    reference_image: &'a RgbImage,
    /// Per object, the reference terrain prepared for Hausdorff distances.
    reference_surfaces: Vec<Option<HausdorffTarget<'a>>>,
    built: Vec<BuiltMeshes>,
    /// The tracer's geometry of one of `built` (its index): the latest built, or the latest
    /// rendered again. Keeping every point's held all 29 of the demo's sets (their triangles,
    /// shading and BVHs) to the end: its peak fell 1.21 -> 1.06 GB without them. A set rendered
    /// again after others (a budget candidate's uniform level) is traced anew from its key.
    live: Option<(usize, SceneGeometry)>,
    rendered: Vec<Rendered>,
    /// What was made and what was reused.
    pub reuse: Reuse,
}

impl<'a> Sweep<'a> {
    /// A sweep against `reference_image`, rendered from `camera` with `sampling`, whose
    /// terrain meshes are `reference_surfaces` ([`reference_surfaces`]).
    pub fn new(
        scene: &'a Scene,
        camera: &'a Camera,
        sampling: Sampling,
        reference_image: &'a RgbImage,
        reference_surfaces: Vec<Option<HausdorffTarget<'a>>>,
    ) -> Self {
        Self {
            scene,
            camera,
            sampling,
            reference_image,
            reference_surfaces,
            built: Vec::new(),
            live: None,
            rendered: Vec::new(),
            reuse: Reuse::default(),
        }
    }

    /// The index of the meshes made from `key`, built and measured when new.
    pub fn meshes(&mut self, key: MeshKey) -> Result<usize> {
        if let Some(i) = self.built.iter().position(|b| b.key == key) {
            self.reuse.mesh_hits += 1;
            return Ok(i);
        }
        let start = Instant::now();
        let meshes = terrain_meshes(self.scene, &key)?;
        let ms = start.elapsed().as_secs_f64() * 1e3;
        self.live = None;
        // One after the other: beside the tracer's BVH build, the closest-point BVH's build and
        // the samples raised the demo's peak by 45 MB (638 -> 593 MB), for no time saved.
        let scores = self.geometry_scores(&meshes);
        let geometry = SceneGeometry::build(self.scene, &as_refs(&meshes));
        self.live = Some((self.built.len(), geometry?));
        self.built.push(BuiltMeshes { key, ms, scores });
        self.reuse.meshes_built += 1;
        Ok(self.built.len() - 1)
    }

    /// The tracer's geometry of the meshes at `index`, traced anew from their key when another
    /// set's is live.
    fn geometry(&mut self, index: usize) -> Result<&SceneGeometry> {
        if !matches!(self.live, Some((live, _)) if live == index) {
            self.live = None;
            let meshes = terrain_meshes(self.scene, &self.built[index].key)?;
            self.live = Some((index, SceneGeometry::build(self.scene, &as_refs(&meshes))?));
            self.reuse.geometry_rebuilds += 1;
        }
        Ok(&self.live.as_ref().expect("set above").1)
    }

    /// The meshes at `index` of [`Sweep::meshes`].
    pub fn built(&self, index: usize) -> &BuiltMeshes {
        &self.built[index]
    }

    /// For each texture set (its sizes and its textures), the index of the meshes at `meshes`
    /// rendered with it; each image rendered when new (and its MSE measured), new sets two at a
    /// time in one pass ([`Renderer::with_sets`]: a plan and its geometry-only image share
    /// their rays).
    pub fn render(
        &mut self,
        meshes: usize,
        sets: &[(&[[u32; 2]], &[MipTexture])],
    ) -> Result<Vec<usize>> {
        let first_new = self.rendered.len();
        let mut indices = Vec::with_capacity(sets.len());
        let mut new: Vec<(&[[u32; 2]], &[MipTexture])> = Vec::new();
        for &(texture_sizes, textures) in sets {
            let known = (self.rendered.iter())
                .map(|r| (r.meshes, r.texture_sizes.as_slice()))
                .chain(new.iter().map(|&(sizes, _)| (meshes, sizes)))
                .position(|(m, sizes)| m == meshes && sizes == texture_sizes);
            match known {
                Some(i) => {
                    self.reuse.render_hits += 1;
                    indices.push(i);
                }
                None => {
                    indices.push(first_new + new.len());
                    new.push((texture_sizes, textures));
                }
            }
        }
        let (scene, camera, render, sampling) =
            (self.scene, self.camera, self.scene.render, self.sampling);
        for pass in new.chunks(2) {
            let geometry = self.geometry(meshes)?;
            let start = Instant::now();
            let images = match pass {
                [(_, a), (_, b)] => Renderer::with_sets(scene, geometry, [*a, *b])
                    .render_sets(camera, render, sampling)
                    .to_vec(),
                _ => {
                    vec![Renderer::new(scene, geometry, pass[0].1).render(camera, render, sampling)]
                }
            };
            let ms = start.elapsed().as_secs_f64() * 1e3;
            for (&(texture_sizes, _), image) in pass.iter().zip(images) {
                let mse = mse(self.reference_image, &image);
                self.rendered.push(Rendered {
                    meshes,
                    texture_sizes: texture_sizes.to_vec(),
                    mse,
                    scored: None,
                    ms,
                    image,
                });
                self.reuse.renders += 1;
            }
        }
        Ok(indices)
    }

    /// The image at `index` of [`Sweep::render`].
    pub fn rendered(&self, index: usize) -> &Rendered {
        &self.rendered[index]
    }

    /// The image at `index` of [`Sweep::render`] with its scores, found the first time.
    pub fn scored(&mut self, index: usize) -> Result<(&Rendered, &Scored)> {
        let reference = self.reference_image;
        let rendered = &mut self.rendered[index];
        if rendered.scored.is_none() {
            let (error, difference) = image_error(reference, &rendered.image)?;
            rendered.scored = Some(Scored { error, difference });
        }
        let rendered = &*rendered;
        Ok((rendered, rendered.scored.as_ref().expect("scored above")))
    }

    /// Size and distance to the reference of `meshes`, per terrain.
    pub fn geometry_scores(&self, meshes: &[Option<TerrainMesh>]) -> GeometryScores {
        let mut scores = GeometryScores::default();
        for (index, mesh) in meshes.iter().enumerate() {
            let (Some(mesh), Some(Some(reference)), Geometry::Terrain(terrain)) = (
                mesh,
                self.reference_surfaces.get(index),
                &self.scene.objects[index].geometry,
            ) else {
                continue;
            };
            let (vertices, triangles) = (mesh.mesh.positions.len(), mesh.mesh.triangles.len());
            scores.geometry_bytes += geometry_bytes(vertices, triangles);
            scores.triangles += triangles;
            scores.hausdorff = scores.hausdorff.max(reference.distance(&mesh.mesh));
            let e = terrain_error(terrain, &mesh.mesh, &self.scene.cameras, self.scene.render);
            scores.terrain.max_vertical = scores.terrain.max_vertical.max(e.max_vertical);
            scores.terrain.rms_vertical = scores.terrain.rms_vertical.max(e.rms_vertical);
            scores.terrain.max_screen_px = scores.terrain.max_screen_px.max(e.max_screen_px);
        }
        scores
    }
}

/// Per object, its reference terrain mesh prepared for Hausdorff distances, `samples` surface
/// samples each.
pub(super) fn reference_surfaces(
    meshes: &[Option<TerrainMesh>],
    samples: usize,
) -> Vec<Option<HausdorffTarget<'_>>> {
    (meshes.iter())
        .map(|m| (m.as_ref()).map(|m| HausdorffTarget::new(&m.mesh, samples)))
        .collect()
}

/// The terrain mesh of every terrain object, cut and refined as `key` says.
pub(super) fn terrain_meshes(scene: &Scene, key: &MeshKey) -> Result<Vec<Option<TerrainMesh>>> {
    (scene.objects.iter().zip(key))
        .map(|(object, made_of)| match (&object.geometry, made_of) {
            (Geometry::Terrain(t), Some((partition, meshing))) => (meshing.build(t, partition))
                .with_context(|| format!("terrain {:?}", object.name))
                .map(Some),
            _ => Ok(None),
        })
        .collect()
}

/// Triangles of every terrain mesh of `meshes`.
pub(super) fn triangle_count(meshes: &[Option<TerrainMesh>]) -> usize {
    meshes
        .iter()
        .flatten()
        .map(|m| m.mesh.triangles.len())
        .sum()
}

/// The meshes as the tracer takes them.
pub(super) fn as_refs(meshes: &[Option<TerrainMesh>]) -> Vec<Option<&TerrainMesh>> {
    meshes.iter().map(Option::as_ref).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eval::{bake_texture_set, TextureCache};
    use crate::scene::Resolution;

    /// A set rendered again after another set was built is traced anew, counted, and draws the
    /// image it drew while it was live.
    #[test]
    fn a_set_rendered_after_another_is_traced_anew_and_draws_the_same_image() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("terrain_fixtures/demo/scene.json");
        let mut scene = crate::scene::load_scene(&path).unwrap();
        scene.render = Resolution {
            width: 48,
            height: 27,
        };
        let work = tempfile::tempdir().unwrap();
        let (small, large) = (
            vec![[4, 4]; scene.textures.len()],
            vec![[8, 8]; scene.textures.len()],
        );
        let mut cache = TextureCache::default();
        let (_, small_textures) =
            bake_texture_set(&scene, &small, &work.path().join("a"), &mut cache, &|| {}).unwrap();
        let (_, large_textures) =
            bake_texture_set(&scene, &large, &work.path().join("b"), &mut cache, &|| {}).unwrap();
        let camera = scene.cameras[0];
        let blank = RgbImage::new(48, 27);
        let surfaces = (scene.objects.iter()).map(|_| None).collect();
        let mut sweep = Sweep::new(&scene, &camera, Sampling::MIP_FILTERED, &blank, surfaces);
        let uniform = |level| super::super::uniform_key(&scene, level);
        let coarse = sweep.meshes(uniform(0)).unwrap();
        let first = sweep.render(coarse, &[(&small, &small_textures)]).unwrap()[0];
        let fine = sweep.meshes(uniform(1)).unwrap();
        let other = sweep.render(fine, &[(&small, &small_textures)]).unwrap()[0];
        let image = |i: usize| &sweep.rendered(i).image;
        assert_ne!(
            image(other),
            image(first),
            "the two sets draw different images"
        );
        assert_eq!(sweep.reuse.geometry_rebuilds, 0, "each rendered while live");
        // The coarse set again, with other textures: traced anew.
        let again = sweep
            .render(
                coarse,
                &[(&large, &large_textures), (&small, &small_textures)],
            )
            .unwrap();
        assert_eq!(sweep.reuse.geometry_rebuilds, 1);
        assert_eq!(again[1], first, "a known image is not rendered again");
        let fresh = Renderer::new(
            &scene,
            &SceneGeometry::build(
                &scene,
                &as_refs(&terrain_meshes(&scene, &uniform(0)).unwrap()),
            )
            .unwrap(),
            &large_textures,
        )
        .render(&camera, scene.render, Sampling::MIP_FILTERED);
        assert_eq!(
            sweep.rendered(again[0]).image,
            fresh,
            "the rebuilt set draws what a fresh one does"
        );
    }
}
