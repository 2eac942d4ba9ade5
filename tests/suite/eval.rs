//! The evaluation renderer against analytic pixels, its determinism, and the geometric metrics.

use crate::common;

use common::SceneDir;
use glam::Vec3;
use lodplan::eval::{
    image_error, terrain_error, tone_map, MipTexture, Renderer, Sampling, DEFAULT_ALBEDO,
};
use lodplan::scene::{load_scene, Geometry, Scene, DEFAULT_LIGHTING as LIGHTING};
use lodplan::subdiv::Scheme;
use lodplan::terrain::build_terrain_mesh;
use lodplan::trace::SceneGeometry;
use serde_json::json;

/// A 33x33 render (odd: the centre pixel's ray is the camera axis) of `objects`.
fn scene_with(
    dir: &SceneDir,
    eye: [f32; 3],
    target: [f32; 3],
    materials: serde_json::Value,
    objects: serde_json::Value,
) -> Scene {
    let path = dir.write_scene(&json!({
        "render": { "width": 33, "height": 33 },
        "cameras": [{ "eye": eye, "target": target, "up": [0, 1, 0.001], "fov_y_deg": 30 }],
        "textures": [{ "name": "t", "usage": "diffuse", "procedural": { "generator": "checker" } }],
        "materials": materials,
        "objects": objects
    }));
    load_scene(&path).unwrap()
}

fn render(scene: &Scene, textures: &[MipTexture]) -> image::RgbImage {
    let geometry = SceneGeometry::build(scene, &[]).unwrap();
    Renderer::new(scene, &geometry, textures).render(
        &scene.cameras[0],
        scene.render,
        Sampling::MIP_FILTERED,
    )
}

fn centre(image: &image::RgbImage) -> [u8; 3] {
    image.get_pixel(image.width() / 2, image.height() / 2).0
}

fn flat_texture(c: f32) -> MipTexture {
    MipTexture::new(1, 1, vec![Vec3::splat(c)])
}

/// A grey 100 x 100 ground seen from 5 units straight above its centre, moved `shift` along
/// x (the image's left: its right is -x here).
fn grey_ground_from_above(dir: &SceneDir, shift: f32) -> Scene {
    scene_with(
        dir,
        [0.0, 5.0, 0.0],
        [0.0, 0.0, 0.0],
        json!([{ "name": "grey" }]),
        json!([{ "name": "ground", "material": "grey", "mesh": { "path": "quad.obj" },
                 "transform": { "translate": [shift, 0, 0], "rotate_deg": [-90, 0, 0],
                                "scale": [100, 100, 1] } }]),
    )
}

/// The default material lit by the sun from straight above and the sky, tone-mapped.
fn lit_grey() -> [u8; 3] {
    tone_map(DEFAULT_ALBEDO * (LIGHTING.sun * LIGHTING.sun_direction.y + LIGHTING.ambient))
}

#[test]
fn a_lit_plane_has_the_lambert_value() {
    let dir = SceneDir::new();
    let scene = grey_ground_from_above(&dir, 0.0);
    let image = render(&scene, &[flat_texture(0.0)]);
    assert_eq!(centre(&image), lit_grey());
    // The plane fills the view: every pixel is lit ground, none is sky.
    assert!(image.pixels().all(|p| p.0 == lit_grey()));
}

#[test]
fn supersampling_averages_the_rays_of_a_pixel_and_changes_nothing_where_they_agree() {
    let dir = SceneDir::new();
    // The ground's edge runs along the view's columns, 2.1 pixels right of the centre: the
    // pixels it crosses are partly ground, partly sky.
    let scene = grey_ground_from_above(&dir, -50.17);
    let geometry = SceneGeometry::build(&scene, &[]).unwrap();
    let textures = [flat_texture(0.0)];
    let renderer = Renderer::new(&scene, &geometry, &textures);
    let (one, four) = [1, 4]
        .map(|rays| {
            let sampling = Sampling { rays, mips: true };
            renderer.render(&scene.cameras[0], scene.render, sampling)
        })
        .into();
    let ground = lit_grey();
    let sky = one.get_pixel(0, one.height() / 2).0;
    assert_ne!(ground, sky);
    assert!(one.pixels().all(|p| p.0 == ground || p.0 == sky));
    for y in 0..one.height() {
        let row = |image: &image::RgbImage| -> Vec<[u8; 3]> {
            (0..image.width())
                .map(|x| image.get_pixel(x, y).0)
                .collect()
        };
        // One ray per pixel: sky up to a column, then ground.
        let edge = row(&one).iter().position(|&p| p == ground).unwrap();
        assert!((17..=19).contains(&edge), "row {y}: edge at column {edge}");
        // Sixteen: the same wherever all rays agree, and the crossed column in between.
        let mixed: Vec<usize> = (row(&four).into_iter().enumerate())
            .filter(|&(_, p)| p != ground && p != sky)
            .map(|(x, _)| x)
            .collect();
        assert_eq!(mixed.len(), 1, "row {y}: mixed pixels at {mixed:?}");
        let between = |p: [u8; 3]| {
            (0..3).all(|c| p[c] > ground[c].min(sky[c]) && p[c] < ground[c].max(sky[c]))
        };
        assert!(between(four.get_pixel(mixed[0] as u32, y).0), "row {y}");
        for (x, (a, b)) in row(&one).into_iter().zip(row(&four)).enumerate() {
            if x + 1 < mixed[0] || x > mixed[0] + 1 {
                assert_eq!(a, b, "pixel ({x}, {y})");
            }
        }
    }
}

#[test]
fn a_textured_quad_shows_its_texels() {
    let dir = SceneDir::new();
    let scene = scene_with(
        &dir,
        [0.0, 0.0, 3.0],
        [0.0, 0.0, 0.0],
        json!([{ "name": "m", "textures": { "diffuse": "t" } }]),
        json!([{ "name": "quad", "material": "m", "mesh": { "path": "quad.obj" } }]),
    );
    // 8x8 texels in four 4x4 blocks: black, white / white, black (row 0 is the top, v = 1).
    let texels = (0..64)
        .map(|i| {
            let (x, y) = (i % 8, i / 8);
            Vec3::splat(if (x < 4) == (y < 4) { 0.0 } else { 1.0 })
        })
        .collect();
    let image = render(&scene, &[MipTexture::new(8, 8, texels)]);
    let irradiance = LIGHTING.sun * LIGHTING.sun_direction.z + LIGHTING.ambient;
    let white = tone_map(irradiance);
    let black = tone_map(Vec3::ZERO);
    // The quad spans 2 * 3 * tan(15 deg) = 1.61 units of view height: 33 / 1.61 = 20.5 pixels
    // per unit. Pixels 5 px from the centre along each diagonal hit block centres (+-0.25 uv).
    let (cx, cy) = (16, 16);
    assert_eq!(image.get_pixel(cx - 5, cy - 5).0, black, "top left");
    assert_eq!(image.get_pixel(cx + 5, cy - 5).0, white, "top right");
    assert_eq!(image.get_pixel(cx - 5, cy + 5).0, white, "bottom left");
    assert_eq!(image.get_pixel(cx + 5, cy + 5).0, black, "bottom right");
    // Outside the quad: the sky.
    let corner = image.get_pixel(0, 16).0;
    let sky_pixel = tone_map(LIGHTING.sky(Vec3::X));
    for (got, want) in corner.iter().zip(sky_pixel) {
        assert!(got.abs_diff(want) <= 1, "{corner:?} vs sky {sky_pixel:?}");
    }
}

#[test]
fn a_mirror_reflects_and_glass_blends() {
    let dir = SceneDir::new();
    for (material, expected) in [
        (
            json!({ "name": "m", "reflective": true }),
            // The mirror faces the camera: the reflected ray returns along +z into the sky.
            Box::new(|direct: Vec3| direct.lerp(LIGHTING.sky(Vec3::Z), 0.9))
                as Box<dyn Fn(Vec3) -> Vec3>,
        ),
        (
            json!({ "name": "m", "transparent": true }),
            Box::new(|direct: Vec3| LIGHTING.sky(-Vec3::Z).lerp(direct, 0.35)),
        ),
    ] {
        let scene = scene_with(
            &dir,
            [0.0, 0.0, 3.0],
            [0.0, 0.0, 0.0],
            json!([material]),
            json!([{ "name": "pane", "material": "m", "mesh": { "path": "quad.obj" } }]),
        );
        let direct = DEFAULT_ALBEDO * (LIGHTING.sun * LIGHTING.sun_direction.z + LIGHTING.ambient);
        let got = centre(&render(&scene, &[flat_texture(0.0)]));
        let want = tone_map(expected(direct));
        for (g, w) in got.iter().zip(want) {
            assert!(g.abs_diff(w) <= 1, "{got:?} vs {want:?}");
        }
    }
}

/// The demo scene at 160x90 with its terrain at level 2 and flat textures.
fn small_demo() -> (
    Scene,
    Vec<MipTexture>,
    Vec<Option<lodplan::terrain::TerrainMesh>>,
) {
    let dir = tempfile::tempdir().unwrap();
    let path = common::demo_with(dir.path(), |s| {
        s["render"] = json!({ "width": 160, "height": 90 });
    });
    let scene = load_scene(&path).unwrap();
    let textures = (0..scene.textures.len())
        .map(|i| {
            let texels = (0..256).map(|t| Vec3::splat(((t * 7 + i * 13) % 256) as f32 / 255.0));
            MipTexture::new(16, 16, texels.collect())
        })
        .collect();
    let meshes = scene
        .objects
        .iter()
        .map(|o| match &o.geometry {
            Geometry::Terrain(t) => Some(
                build_terrain_mesh(
                    t,
                    &t.leaf_grid(),
                    &vec![2; t.leaf_grid().regions.len()],
                    Scheme::Sqrt3,
                )
                .unwrap(),
            ),
            Geometry::Mesh(_) => None,
        })
        .collect();
    (scene, textures, meshes)
}

#[test]
fn rendering_is_deterministic_across_runs_and_thread_counts() {
    let (scene, textures, meshes) = small_demo();
    let refs: Vec<_> = meshes.iter().map(Option::as_ref).collect();
    let draw = || {
        let geometry = SceneGeometry::build(&scene, &refs).unwrap();
        Renderer::new(&scene, &geometry, &textures).render(
            &scene.cameras[0],
            scene.render,
            Sampling::MIP_FILTERED,
        )
    };
    let first = draw();
    let second = draw();
    let one_thread = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap()
        .install(draw);
    assert_eq!(first.as_raw(), second.as_raw());
    assert_eq!(first.as_raw(), one_thread.as_raw());
    let (same, _) = image_error(&first, &second).unwrap();
    assert_eq!((same.mse, same.psnr, same.flip), (0.0, None, 0.0));
    // Not a blank image: the terrain, the bunny and the sky are all there.
    let distinct: std::collections::BTreeSet<[u8; 3]> = first.pixels().map(|p| p.0).collect();
    assert!(distinct.len() > 100, "{} colours", distinct.len());
}

/// One pass over two texture sets (`compare` draws each plan with its own textures and the
/// reference's) draws each set's image bit for bit as a pass of its own does: the demo, with
/// its mirror, its bump map and its normal map, under two unrelated sets.
#[test]
fn two_texture_sets_in_one_pass_draw_what_each_draws_alone() {
    let (scene, textures, meshes) = small_demo();
    let other: Vec<MipTexture> = (0..scene.textures.len())
        .map(|i| {
            let texels = (0..64).map(|t| Vec3::splat(((t * 29 + i * 5) % 64) as f32 / 63.0));
            MipTexture::new(8, 8, texels.collect())
        })
        .collect();
    let refs: Vec<_> = meshes.iter().map(Option::as_ref).collect();
    let geometry = SceneGeometry::build(&scene, &refs).unwrap();
    let alone = |set: &[MipTexture]| {
        Renderer::new(&scene, &geometry, set).render(
            &scene.cameras[0],
            scene.render,
            Sampling::MIP_FILTERED,
        )
    };
    let [first, second] = Renderer::with_sets(&scene, &geometry, [&textures[..], &other[..]])
        .render_sets(&scene.cameras[0], scene.render, Sampling::MIP_FILTERED);
    assert_ne!(
        first.as_raw(),
        second.as_raw(),
        "the sets draw different images"
    );
    assert_eq!(first.as_raw(), alone(&textures).as_raw());
    assert_eq!(second.as_raw(), alone(&other).as_raw());
}

#[test]
fn terrain_without_its_mesh_is_an_error() {
    let (scene, _, _) = small_demo();
    let err = SceneGeometry::build(&scene, &[]).err().unwrap();
    assert!(format!("{err:#}").contains("terrain"), "{err:#}");
}

#[test]
fn a_ramp_is_exact_and_the_dem_error_shrinks_with_level() {
    let dir = SceneDir::new();
    // A linear ramp: bilinear sampling is linear, so every level represents it exactly.
    let ramp = image::ImageBuffer::from_fn(9, 9, |x, _| image::Luma([(x * 8000) as u16]));
    ramp.save(dir.path("ramp.png")).unwrap();
    let path = dir.write_scene(&json!({
        "render": { "width": 64, "height": 64 },
        "cameras": [{ "eye": [0, 10, 10], "target": [0, 0, 0], "fov_y_deg": 40 }],
        "materials": [{ "name": "m" }],
        "objects": [{ "name": "t", "material": "m",
                      "terrain": { "heightmap": "ramp.png", "size": [8, 8], "height_scale": 2, "regions": [2, 2] } }]
    }));
    let scene = load_scene(&path).unwrap();
    let Geometry::Terrain(terrain) = &scene.objects[0].geometry else {
        unreachable!()
    };
    for level in 0..4 {
        let mesh =
            build_terrain_mesh(terrain, &terrain.leaf_grid(), &[level; 4], Scheme::Sqrt3).unwrap();
        let e = terrain_error(terrain, &mesh.mesh, &scene.cameras, scene.render);
        assert!(e.max_vertical < 1e-4, "level {level}: {e:?}");
    }

    let (demo, _, _) = small_demo();
    let Geometry::Terrain(dem) = &demo.objects[0].geometry else {
        unreachable!()
    };
    let error = |level| {
        let mesh = build_terrain_mesh(
            dem,
            &dem.leaf_grid(),
            &vec![level; dem.leaf_grid().regions.len()],
            Scheme::Sqrt3,
        )
        .unwrap();
        terrain_error(dem, &mesh.mesh, &demo.cameras, demo.render)
    };
    let (coarse, fine) = (error(0), error(4));
    assert!(
        fine.rms_vertical < 0.5 * coarse.rms_vertical,
        "{coarse:?} {fine:?}"
    );
    assert!(
        fine.max_screen_px < coarse.max_screen_px,
        "{coarse:?} {fine:?}"
    );
    assert!(coarse.max_vertical.is_finite() && coarse.max_vertical > 0.0);
}
