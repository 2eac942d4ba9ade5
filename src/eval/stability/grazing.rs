//! The grazing sweep: a textured plane and a flat terrain region from facing to edge-on.
use super::plan;
use crate::prepass::{Backend, Source};
use crate::scene::{
    Camera, Geometry, HeightMap, Material, Object, PlanSettings, Scene, Shading, Terrain, Texture,
    TextureSource, TextureUsage, TriMesh, UvTransform,
};
use anyhow::Result;
use glam::{Mat4, Vec2, Vec3};
use serde::{Deserialize, Serialize};

/// How far the grazing plane's width requirement may drop from one angle to the next. Within
/// 2 degrees of edge-on the plane is a sliver a few raster pixels tall, and the pixel centres
/// that sample it miss its near edge by up to half a pixel: on the 512x384 raster of the sweep
/// that under-asks by up to 9 % (88 to 89.5 degrees); below 2 raster pixels the thin-object
/// footprint takes over and asks for the near edge again.
pub const GRAZING_DROP_TOLERANCE: f64 = 0.1;

/// One view angle of the grazing sweep.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GrazingPoint {
    /// Angle between the view and the quad's normal, degrees.
    pub angle_deg: f32,
    /// The plane's texture: continuous requirement (`null` when infinite or unseen), planned
    /// size and source.
    pub required: Option<[f64; 2]>,
    /// Planned `[width, height]` of the texture.
    pub planned: [u32; 2],
    /// Where the decisive footprint was observed.
    pub source: Source,
    /// The terrain region's level and finest footprint.
    pub level: u32,
    /// The terrain's finest world length per pixel; `null` when unseen.
    pub world_per_pixel: Option<f64>,
}

/// The grazing sweep: a textured quad and a terrain seen ever closer to edge-on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GrazingSweep {
    /// Every angle, in increasing order.
    pub points: Vec<GrazingPoint>,
    /// Every point planned the plane and the region (nothing lost, nothing infinite).
    pub all_finite: bool,
    /// The largest relative drop of the texture width from one angle to the next (0 when it
    /// never drops).
    pub largest_width_drop: f64,
    /// The region level never drops, and the width drops by at most [`GRAZING_DROP_TOLERANCE`].
    pub monotone: bool,
    /// No planned size exceeds `max_size`.
    pub within_max_size: bool,
}

/// A scene of one object seen by one camera 5 units away, at the render and raster sizes and
/// plan settings of `like`.
fn single_object_scene(
    like: &Scene,
    camera: Camera,
    material: Material,
    geometry: Geometry,
) -> Scene {
    let checker = TextureSource::Procedural {
        generator: "checker".to_string(),
        params: Default::default(),
        function: crate::texture::Generator::parse("checker", &Default::default())
            .expect("the checker generator takes no parameters"),
    };
    Scene {
        path: like.path.clone(),
        render: like.render,
        raster: like.raster,
        cameras: vec![camera],
        camera_names: vec!["grazing".to_string()],
        textures: vec![Texture {
            name: "checker".to_string(),
            usage: TextureUsage::Diffuse,
            source: checker,
        }],
        materials: vec![material],
        objects: vec![Object {
            normal_map: None,
            name: "subject".to_string(),
            material: 0,
            geometry,
        }],
        lights: like.lights,
        plan: PlanSettings {
            guard_band: 0.0,
            ..like.plan.clone()
        },
    }
}

pub(super) fn grazing(
    like: &Scene,
    backend: &Backend,
    angles: &[f32],
    step: &dyn Fn(&str),
) -> Result<GrazingSweep> {
    let textured = Material {
        name: "textured".to_string(),
        slots: [("diffuse".to_string(), 0)].into_iter().collect(),
        uv_transform: UvTransform::default(),
        transparent: false,
        reflective: false,
        shading: Shading::of_scene_material(false, false, [("diffuse", TextureUsage::Diffuse)]),
    };
    let mut points = Vec::new();
    for &angle in angles {
        let (s, c) = angle.to_radians().sin_cos();
        // A 2 x 2 plane tilted about x by `angle`, its top edge towards the camera at z = 5.
        let corner = |u: f32, v: f32| Vec3::new(u, v * c, v * s);
        let plane = TriMesh {
            positions: vec![
                corner(-1.0, -1.0),
                corner(1.0, -1.0),
                corner(1.0, 1.0),
                corner(-1.0, 1.0),
            ],
            uvs: Some(vec![Vec2::ZERO, Vec2::X, Vec2::ONE, Vec2::Y]),
            triangles: vec![[0, 1, 2], [0, 2, 3]],
        };
        let facing = Camera {
            eye: Vec3::new(0.0, 0.0, 5.0),
            target: Vec3::ZERO,
            up: Vec3::Y,
            fov_y_deg: 40.0,
            near: 0.01,
            far: 1000.0,
        };
        let p = plan(
            &single_object_scene(like, facing, textured.clone(), Geometry::Mesh(plane)),
            backend,
        )?;
        step("grazing: plane");
        // A flat 4 x 4 terrain, one region, seen from 5 units at elevation 90 - angle.
        let (se, ce) = (90.0 - angle).to_radians().sin_cos();
        let orbit = Camera {
            eye: Vec3::new(0.0, 5.0 * se, 5.0 * ce),
            up: Vec3::new(0.0, ce, -se),
            ..facing
        };
        let terrain = Terrain {
            heightmap: HeightMap {
                path: "flat (built in)".into(),
                width: 65,
                height: 65,
                values: vec![0.0; 65 * 65],
            },
            sampling: Default::default(),
            size: Vec2::splat(4.0),
            height_scale: 1.0,
            height_offset: 0.0,
            leaves: [1, 1],
            regions: crate::terrain::Regions::Given(crate::terrain::Partition::leaf_grid([1, 1])),
            cells_per_region: [1, 1],
            transform: Mat4::IDENTITY,
            normal_frame: Default::default(),
        };
        let t = plan(
            &single_object_scene(like, orbit, textured.clone(), Geometry::Terrain(terrain)),
            backend,
        )?;
        step("grazing: terrain");
        let region = &t.objects[0].regions[0];
        let texture = &p.textures[0];
        points.push(GrazingPoint {
            angle_deg: angle,
            required: texture.required,
            planned: [texture.width, texture.height],
            source: texture.source,
            level: region.level,
            world_per_pixel: region.world_per_pixel,
        });
    }
    let all_finite = points
        .iter()
        .all(|p| p.required.is_some() && p.world_per_pixel.is_some());
    let width = |p: &GrazingPoint| p.required.map_or(0.0, |r| r[0]);
    let largest_width_drop = points
        .windows(2)
        .map(|w| (1.0 - width(&w[1]) / width(&w[0])).max(0.0))
        .fold(0.0, f64::max);
    let monotone = largest_width_drop <= GRAZING_DROP_TOLERANCE
        && points.windows(2).all(|w| w[1].level >= w[0].level);
    let max = like.plan.max_size;
    let within_max_size = points
        .iter()
        .all(|p| p.planned[0] <= max && p.planned[1] <= max);
    Ok(GrazingSweep {
        points,
        all_finite,
        largest_width_drop,
        monotone,
        within_max_size,
    })
}
