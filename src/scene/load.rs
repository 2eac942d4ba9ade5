//! Reading a scene file: parse, resolve paths against the scene's folder, validate references.

use super::format::{
    CameraFile, CameraPathFile, ObjectFile, ReflectionPolicy, SceneFile, TextureFile, TransformFile,
};
use super::from_gltf;
use super::{
    Camera, Geometry, HeightMap, Material, Object, Scene, Shading, Terrain, Texture, TextureSource,
};
use super::{Lighting, Resolution, TextureUsage, TriMesh};
use crate::terrain::{adaptive_leaf_grid, NormalFrame, Partition, Regions};
use crate::texture::ImageOrigin;
use anyhow::{bail, Context, Result};
use glam::{EulerRot, Mat4, Quat, Vec2, Vec3};
use std::collections::BTreeMap;
use std::path::Path;

/// Long side of the default prepass resolution.
pub const DEFAULT_RASTER_LONG_SIDE: u32 = 512;

/// Loads and validates the scene at `path`. Every error names the scene file, and the element
/// (camera, texture, material, object) and file at fault.
///
/// ```
/// let demo = concat!(env!("CARGO_MANIFEST_DIR"), "/terrain_fixtures/demo/scene.json");
/// let scene = lodplan::scene::load_scene(std::path::Path::new(demo))?;
/// let names: Vec<&str> = scene.objects.iter().map(|o| o.name.as_str()).collect();
/// assert_eq!(names, ["terrain", "bunny", "mirror", "sign_behind_camera"]);
/// let missing = lodplan::scene::load_scene(std::path::Path::new("no/such/scene.json"));
/// assert!(format!("{:#}", missing.unwrap_err()).contains("no/such/scene.json"));
/// # anyhow::Ok(())
/// ```
pub fn load_scene(path: &Path) -> Result<Scene> {
    if is_gltf(path) {
        return load_gltf(path);
    }
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read scene {}", path.display()))?;
    parse(&text, path)
}

/// Whether `path` names a glTF file (`.gltf` or `.glb`) rather than a scene file.
pub fn is_gltf(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("gltf") || e.eq_ignore_ascii_case("glb"))
}

/// Render size of a glTF given directly (a scene file sets its own).
pub const GLTF_RENDER: Resolution = Resolution {
    width: 1920,
    height: 1080,
};

/// A glTF given directly: the scene of one glTF object with its own cameras as the views,
/// rendered at [`GLTF_RENDER`], every plan setting at its default.
fn load_gltf(path: &Path) -> Result<Scene> {
    let name = path
        .file_stem()
        .map_or("gltf".into(), |s| s.to_string_lossy().into_owned());
    let file_name = path
        .file_name()
        .with_context(|| format!("{} names no file", path.display()))?;
    let scene = serde_json::json!({
        "render": GLTF_RENDER,
        "materials": [],
        "objects": [{"name": name, "gltf": {"path": file_name.to_string_lossy(), "cameras": true}}],
    });
    let file: SceneFile = serde_json::from_value(scene).context("the scene of a glTF")?;
    resolve(file, path).with_context(|| format!("scene {}", path.display()))
}

/// A scene from JSON text, its relative paths resolved against `base` (a folder): for callers
/// that build scenes in memory. Errors name the scene `<base>/<scene>`.
pub fn load_scene_str(json: &str, base: &Path) -> Result<Scene> {
    parse(json, &base.join("<scene>"))
}

fn parse(text: &str, path: &Path) -> Result<Scene> {
    let file: SceneFile = serde_json::from_str(text)
        .with_context(|| format!("scene {} is not a valid scene description", path.display()))?;
    resolve(file, path).with_context(|| format!("scene {}", path.display()))
}

fn resolve(file: SceneFile, path: &Path) -> Result<Scene> {
    let dir = path.parent().unwrap_or_else(|| Path::new("."));
    check_resolution(file.render, "render")?;
    let raster = match file.raster {
        Some(r) => {
            check_resolution(r, "raster")?;
            r
        }
        None => default_raster(file.render),
    };
    // glTF objects first: they bring views, textures and materials of their own.
    let imports = file
        .objects
        .iter()
        .map(|o| import_gltf(o, dir).with_context(|| format!("object {:?}", o.name)))
        .collect::<Result<Vec<_>>>()?;
    let (cameras, camera_names) = resolve_cameras(&file, &imports)?;
    let mut textures = file
        .textures
        .iter()
        .map(|t| resolve_texture(t, dir))
        .collect::<Result<Vec<_>>>()?;
    let texture_index = unique_names(textures.iter().map(|t| t.name.as_str()), "texture")?;
    let mut materials = file
        .materials
        .iter()
        .map(|m| {
            let slots = m
                .textures
                .iter()
                .map(|(slot, tex)| match texture_index.get(tex.as_str()) {
                    Some(&i) => Ok((slot.clone(), i)),
                    None => bail!(
                        "material {:?} slot {slot:?} names texture {tex:?}, which is not defined",
                        m.name
                    ),
                })
                .collect::<Result<BTreeMap<_, _>>>()?;
            let uv = m.uv_transform;
            let finite = uv.scale.iter().chain(&uv.offset).all(|v| v.is_finite())
                && uv.rotation_deg.is_finite();
            if !finite {
                bail!("material {:?}: uv_transform must be finite", m.name);
            }
            let shading = Shading::of_scene_material(
                m.transparent,
                m.reflective,
                slots
                    .iter()
                    .map(|(slot, &t)| (slot.as_str(), textures[t].usage)),
            );
            Ok(Material {
                name: m.name.clone(),
                slots,
                uv_transform: uv,
                transparent: m.transparent,
                reflective: m.reflective,
                shading,
            })
        })
        .collect::<Result<Vec<_>>>()?;
    let material_index: BTreeMap<String, usize> =
        unique_names(materials.iter().map(|m| m.name.as_str()), "material")?
            .into_iter()
            .map(|(name, i)| (name.to_string(), i))
            .collect();
    let mut objects = Vec::new();
    for (o, import) in file.objects.iter().zip(imports) {
        match import {
            Some(import) => splice_gltf(import, &mut textures, &mut materials, &mut objects),
            None => {
                let name = o.material.as_deref().with_context(|| {
                    format!(
                        "object {:?} has no material (meshes and terrains need one)",
                        o.name
                    )
                })?;
                let material = *material_index.get(name).with_context(|| {
                    format!(
                        "object {:?} names material {name:?}, which is not defined",
                        o.name
                    )
                })?;
                let geometry = resolve_geometry(o, dir, materials[material].is_textured())
                    .with_context(|| format!("object {:?}", o.name))?;
                objects.push(Object {
                    name: o.name.clone(),
                    material,
                    geometry,
                    normal_map: None,
                });
            }
        }
    }
    unique_names(textures.iter().map(|t| t.name.as_str()), "texture")?;
    unique_names(materials.iter().map(|m| m.name.as_str()), "material")?;
    unique_names(objects.iter().map(|o| o.name.as_str()), "object")?;
    add_terrain_normal_maps(&file, &mut textures, &mut objects)?;
    check_plan_settings(&file)?;
    Ok(Scene {
        path: path.to_path_buf(),
        render: file.render,
        raster,
        cameras,
        camera_names,
        textures,
        materials,
        objects,
        lights: Lighting::from_file(&file.lights)?,
        plan: file.plan,
    })
}

/// The glTF an object names, read (`None` for meshes and terrains).
fn import_gltf(o: &ObjectFile, dir: &Path) -> Result<Option<from_gltf::Imported>> {
    let Some(source) = &o.gltf else {
        return Ok(None);
    };
    if o.mesh.is_some() || o.terrain.is_some() {
        bail!("give exactly one of \"mesh\", \"terrain\" or \"gltf\"");
    }
    if o.material.is_some() {
        bail!("a glTF object brings its own materials; remove \"material\"");
    }
    let transform = object_matrix(&o.transform)?;
    from_gltf::import(&dir.join(&source.path), &o.name, transform, source.cameras).map(Some)
}

/// Appends an imported glTF's textures, materials and objects, renumbering its references.
fn splice_gltf(
    import: from_gltf::Imported,
    textures: &mut Vec<Texture>,
    materials: &mut Vec<Material>,
    objects: &mut Vec<Object>,
) {
    let (texture_base, material_base) = (textures.len(), materials.len());
    textures.extend(import.textures);
    materials.extend(import.materials.into_iter().map(|mut m| {
        m.slots.values_mut().for_each(|t| *t += texture_base);
        m
    }));
    objects.extend(
        import
            .objects
            .into_iter()
            .map(|(name, material, mesh)| Object {
                name,
                material: material_base + material,
                geometry: Geometry::Mesh(mesh),
                normal_map: None,
            }),
    );
}

/// Every view of the scene with its name: the listed cameras, then the path's samples, then the
/// cameras of glTF objects that ask for theirs.
fn resolve_cameras(
    file: &SceneFile,
    imports: &[Option<from_gltf::Imported>],
) -> Result<(Vec<Camera>, Vec<String>)> {
    let mut views = Vec::new();
    for (i, c) in file.cameras.iter().enumerate() {
        let name = match &c.name {
            Some(n) => n.clone(),
            None => format!("camera {}", i + 1),
        };
        if c.time.is_some() {
            bail!("camera {name:?}: `time` belongs to camera_path keyframes, not to cameras");
        }
        let camera = camera_of(c);
        camera.validate(&format!("camera {name:?}"))?;
        views.push((camera, name));
    }
    if let Some(path) = &file.camera_path {
        views.extend(sample_camera_path(path)?);
    }
    views.extend(
        imports
            .iter()
            .flatten()
            .flat_map(|i| i.cameras.iter().cloned()),
    );
    if views.is_empty() {
        if file
            .objects
            .iter()
            .any(|o| o.gltf.as_ref().is_some_and(|g| g.cameras))
        {
            bail!("no cameras: the glTF has no camera, and a plan needs at least one view (add one to the file, or give it in a scene file's \"cameras\" with the glTF as an object)");
        }
        bail!("no cameras: a plan needs at least one view (\"cameras\" or \"camera_path\")");
    }
    Ok(views.into_iter().unzip())
}

/// The camera a file entry describes (before validation).
fn camera_of(c: &CameraFile) -> Camera {
    Camera {
        eye: c.eye.into(),
        target: c.target.into(),
        up: c.up.into(),
        fov_y_deg: c.fov_y_deg,
        near: c.near,
        far: c.far,
    }
}

/// The path's `samples` views, evenly spaced in time over its keyframes.
fn sample_camera_path(path: &CameraPathFile) -> Result<Vec<(Camera, String)>> {
    let keys = &path.keyframes;
    if keys.is_empty() {
        bail!("camera_path: needs at least one keyframe");
    }
    if path.samples == 0 || path.samples > 10_000 {
        bail!(
            "camera_path: samples must be between 1 and 10000, got {}",
            path.samples
        );
    }
    let mut times = Vec::with_capacity(keys.len());
    for (i, k) in keys.iter().enumerate() {
        let what = format!("camera_path keyframe {}", i + 1);
        if k.name.is_some() {
            bail!("{what}: keyframes have no `name` (path views are named by their time)");
        }
        let Some(time) = k.time else {
            bail!("{what}: needs a `time`");
        };
        if !time.is_finite() || times.last().is_some_and(|&before| time <= before) {
            bail!("{what}: time {time} must be finite and later than the one before");
        }
        times.push(time);
        camera_of(k).validate(&what)?;
    }
    let (first, last) = (times[0], times[times.len() - 1]);
    (0..path.samples)
        .map(|s| {
            let f = if path.samples == 1 {
                0.0
            } else {
                s as f32 / (path.samples - 1) as f32
            };
            let time = first + (last - first) * f;
            let next = times.partition_point(|&t| t <= time).clamp(1, keys.len());
            let (a, b) = (next - 1, next.min(keys.len() - 1));
            let w = if times[b] > times[a] {
                ((time - times[a]) / (times[b] - times[a])).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let (ca, cb) = (camera_of(&keys[a]), camera_of(&keys[b]));
            let lerp = |x: f32, y: f32| x + (y - x) * w;
            let camera = Camera {
                eye: ca.eye.lerp(cb.eye, w),
                target: ca.target.lerp(cb.target, w),
                up: ca.up.lerp(cb.up, w),
                fov_y_deg: lerp(ca.fov_y_deg, cb.fov_y_deg),
                near: lerp(ca.near, cb.near),
                far: lerp(ca.far, cb.far),
            };
            let name = format!("path {time:.3} s");
            camera.validate(&format!("camera_path at {time} s"))?;
            Ok((camera, name))
        })
        .collect()
}

fn check_resolution(r: Resolution, what: &str) -> Result<()> {
    const LIMIT: u32 = 1 << 15;
    if r.width == 0 || r.height == 0 || r.width > LIMIT || r.height > LIMIT {
        bail!(
            "{what} resolution {}x{} must be between 1 and {LIMIT} on each side",
            r.width,
            r.height
        );
    }
    Ok(())
}

/// The render resolution scaled so its long side is [`DEFAULT_RASTER_LONG_SIDE`] (never up).
pub fn default_raster(render: Resolution) -> Resolution {
    let long = render.width.max(render.height);
    if long <= DEFAULT_RASTER_LONG_SIDE {
        return render;
    }
    let scale = DEFAULT_RASTER_LONG_SIDE as f64 / long as f64;
    Resolution {
        width: ((render.width as f64 * scale).round() as u32).max(1),
        height: ((render.height as f64 * scale).round() as u32).max(1),
    }
}

fn check_plan_settings(file: &SceneFile) -> Result<()> {
    let p = &file.plan;
    if p.min_size == 0 || p.min_size > p.max_size {
        bail!(
            "plan: need 1 <= min_size <= max_size, got {} and {}",
            p.min_size,
            p.max_size
        );
    }
    if p.procedural_reference_size == 0 {
        bail!("plan: procedural_reference_size must be at least 1");
    }
    if let Some(k) = p.texels_per_pixel {
        if !(k.is_finite() && (0.125..=16.0).contains(&k)) {
            bail!("plan.texels_per_pixel must be between 0.125 and 16, got {k}");
        }
    }
    let sub = &p.subdivision;
    if !(sub.pixel_error.is_finite() && sub.pixel_error > 0.0) {
        bail!(
            "plan.subdivision.pixel_error must be positive, got {}",
            sub.pixel_error
        );
    }
    if let Some(t) = sub.tin_tolerance {
        if !(t.is_finite() && t > 0.0) {
            bail!("plan.subdivision.tin_tolerance must be positive, got {t}");
        }
    }
    if !(sub.silhouette_error > 0.0 && sub.silhouette_error <= 1.0) {
        bail!(
            "plan.subdivision.silhouette_error must be in (0, 1] (a fraction of pixel_error), got {}",
            sub.silhouette_error
        );
    }
    if let Some(k) = sub.texel_grid_cells.filter(|k| !(1..=64).contains(k)) {
        bail!("plan.subdivision.texel_grid_cells must be 1 to 64, got {k}");
    }
    if sub.min_level > sub.max_level || sub.max_level > 30 {
        bail!(
            "plan.subdivision: need min_level <= max_level <= 30, got {} and {}",
            sub.min_level,
            sub.max_level
        );
    }
    let r = &p.reflections;
    if r.policy == ReflectionPolicy::Traced && r.max_bounces == 0 {
        bail!("plan.reflections.max_bounces is 0, but policy \"traced\" needs at least one bounce (use policy \"screen-cap\" to plan reflections without tracing)");
    }
    if r.max_bounces > 64 {
        bail!(
            "plan.reflections.max_bounces must be at most 64, got {}",
            r.max_bounces
        );
    }
    let blur = p.transparency.refraction_blur;
    if !(blur.is_finite() && blur >= 1.0) {
        bail!(
            "plan.transparency.refraction_blur must be a finite factor of at least 1, got {blur}"
        );
    }
    if !(p.guard_band.is_finite() && (0.0..=1.0).contains(&p.guard_band)) {
        bail!(
            "plan.guard_band must be between 0 and 1 (a fraction of the image per side), got {}",
            p.guard_band
        );
    }
    if let Some((usage, bias)) = p.usage_bias.iter().find(|(_, b)| b.abs() > 16) {
        bail!("plan: usage_bias for {usage:?} is {bias}; more than 16 levels is no bias");
    }
    Ok(())
}

fn unique_names<'a>(
    names: impl Iterator<Item = &'a str>,
    what: &str,
) -> Result<BTreeMap<&'a str, usize>> {
    let mut index = BTreeMap::new();
    for (i, name) in names.enumerate() {
        if index.insert(name, i).is_some() {
            bail!("{what} name {name:?} is used twice");
        }
    }
    Ok(index)
}

/// How many times the height map's size a mesh-frame normal map may be planned. The map holds
/// the surface's normal in the frame the mesh interpolates, which turns at every triangle edge;
/// a texel either side of an edge holds one triangle's frame, so the seam it shows is a texel
/// wide, and at the height map's own size a texel was many pixels (the demo's map was planned
/// 120 x 91 where its view asked 2990 x 1385) and too coarse for the bilinear surface's creases.
/// At up to 4x, against Cycles' own displacement of the ground fixture shaded by its diced
/// surface alone, its plans' MSE fell 2.67 / 1.43 / 1.02 -> 1.45 / 0.36 / 0.31 at 4 / 1 / 0.25 px
/// (docs/src/results.md).
const MESH_FRAME_MAP_SCALE: u32 = 4;

/// A normal-map texture `<object>.normal` for every terrain that asks for one (the default):
/// planned and baked like any texture, on the terrain's own UVs.
fn add_terrain_normal_maps(
    file: &SceneFile,
    textures: &mut Vec<Texture>,
    objects: &mut [Object],
) -> Result<()> {
    for (index, (object, source)) in objects.iter_mut().zip(&file.objects).enumerate() {
        let (Geometry::Terrain(terrain), Some(t)) = (&object.geometry, &source.terrain) else {
            continue;
        };
        if !t.normal_map {
            if t.normal_frame.is_some() {
                bail!(
                    "terrain {:?} sets \"normal_frame\" but has no normal map (\"normal_map\": \
                     false): there is no map to bake in a frame",
                    object.name
                );
            }
            continue;
        }
        let name = format!("{}.normal", object.name);
        if textures.iter().any(|t| t.name == name) {
            bail!(
                "texture name {name:?} is taken by terrain {:?}'s normal map; rename the \
                 texture or set the terrain's \"normal_map\": false",
                object.name
            );
        }
        // In the mesh's frame the glTF's map also carries the frame's turn at every triangle
        // edge, finer than the height map's samples: its cap is finer too.
        let scale = match terrain.normal_frame {
            NormalFrame::Mesh => MESH_FRAME_MAP_SCALE,
            NormalFrame::Flat => 1,
        };
        let samples = [terrain.heightmap.width, terrain.heightmap.height];
        textures.push(Texture {
            name,
            usage: TextureUsage::Normal,
            source: TextureSource::TerrainNormal {
                object: index,
                width: samples[0].saturating_mul(scale),
                height: samples[1].saturating_mul(scale),
                samples,
            },
        });
        object.normal_map = Some(textures.len() - 1);
    }
    Ok(())
}

fn resolve_texture(t: &TextureFile, dir: &Path) -> Result<Texture> {
    let source = match (&t.image, &t.procedural) {
        (Some(image), None) => {
            let origin = ImageOrigin::File(dir.join(&image.path));
            let (width, height) = origin
                .dimensions()
                .with_context(|| format!("texture {:?}", t.name))?;
            TextureSource::Image {
                origin,
                width,
                height,
            }
        }
        (None, Some(p)) => TextureSource::Procedural {
            generator: p.generator.clone(),
            params: p.params.clone(),
            function: crate::texture::Generator::parse(&p.generator, &p.params)
                .with_context(|| format!("texture {:?}: generator {:?}", t.name, p.generator))?,
        },
        _ => bail!(
            "texture {:?}: give exactly one of \"image\" or \"procedural\"",
            t.name
        ),
    };
    Ok(Texture {
        name: t.name.clone(),
        usage: t.usage,
        source,
    })
}

fn object_matrix(t: &TransformFile) -> Result<Mat4> {
    let all = t.translate.iter().chain(&t.rotate_deg).chain(&t.scale);
    if !all.clone().all(|v| v.is_finite()) {
        bail!("transform must be finite");
    }
    if t.scale.contains(&0.0) {
        bail!("transform scale {:?} has a zero axis", t.scale);
    }
    let [rx, ry, rz] = t.rotate_deg.map(f32::to_radians);
    Ok(Mat4::from_scale_rotation_translation(
        Vec3::from(t.scale),
        Quat::from_euler(EulerRot::ZYX, rz, ry, rx),
        Vec3::from(t.translate),
    ))
}

fn resolve_geometry(o: &ObjectFile, dir: &Path, textured: bool) -> Result<Geometry> {
    let transform = object_matrix(&o.transform)?;
    match (&o.mesh, &o.terrain) {
        (Some(mesh), None) => {
            let path = dir.join(&mesh.path);
            let mut mesh = TriMesh::load_obj(&path)?;
            if textured && mesh.uvs.is_none() {
                bail!(
                    "OBJ {} has no texture coordinates, but its material {:?} is textured",
                    path.display(),
                    o.material
                );
            }
            mesh.transform(transform);
            Ok(Geometry::Mesh(mesh))
        }
        (None, Some(t)) => {
            let heightmap = HeightMap::load(&dir.join(&t.heightmap))?;
            let size = Vec2::from(t.size);
            if !(size.is_finite() && size.x > 0.0 && size.y > 0.0) {
                bail!("terrain size {:?} must be positive and finite", t.size);
            }
            if !(t.height_scale.is_finite() && t.height_offset.is_finite()) {
                bail!("terrain height_scale and height_offset must be finite");
            }
            let cells = [heightmap.width - 1, heightmap.height - 1];
            if let Some(regions) = t.regions {
                if regions.iter().zip(cells).any(|(&r, m)| r == 0 || r > m) {
                    bail!(
                        "terrain region grid {regions:?} must be between 1x1 and the height map's {}x{} cells ({})",
                        cells[0],
                        cells[1],
                        heightmap.path.display()
                    );
                }
            }
            if t.cells_per_region.contains(&0) {
                bail!(
                    "terrain cells_per_region {:?} must be at least 1x1",
                    t.cells_per_region
                );
            }
            Ok(Geometry::Terrain(Terrain {
                heightmap,
                sampling: t.sampling,
                size,
                height_scale: t.height_scale,
                height_offset: t.height_offset,
                leaves: t.regions.unwrap_or_else(|| adaptive_leaf_grid(cells)),
                regions: match t.regions {
                    Some(grid) => Regions::Given(Partition::leaf_grid(grid)),
                    None => Regions::Quadtree,
                },
                cells_per_region: t.cells_per_region,
                transform,
                normal_frame: t.normal_frame.unwrap_or_default(),
            }))
        }
        _ => bail!("give exactly one of \"mesh\" or \"terrain\""),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_raster_keeps_the_aspect_with_a_long_side_of_512() {
        let r = |width, height| Resolution { width, height };
        assert_eq!(default_raster(r(1920, 1080)), r(512, 288));
        assert_eq!(default_raster(r(1080, 1920)), r(288, 512));
        assert_eq!(default_raster(r(300, 200)), r(300, 200));
    }
}
