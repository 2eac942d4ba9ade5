//! Where one raster pass fails: objects seen only in mirrors (three policies), objects behind
//! glass, several views. Analytic expectations throughout: a facing quad of side `s` at distance
//! `d` needs `s * H / (2 d tan(fov / 2))` texels, wherever the path to it bends.

use crate::common;

use common::{assert_close, backends, pixels_per_unit, SceneDir};
use lodplan::lod::Plan;
use lodplan::lod::{plan_loaded, PlanRun};
use lodplan::prepass::{Backend, Source};
use lodplan::scene::load_scene;
use serde_json::{json, Value};
use std::path::Path;

const H: f32 = 768.0;
const FOV: f32 = 40.0;

/// The camera at the origin looks down -z at a mirror (side 8, reflective, untextured) `a`
/// units away; a textured unit quad "b" hangs `c` units behind the camera, facing the mirror:
/// no view sees it directly, and its reflection is `2 a + c` units away along the ray.
fn mirror_scene(a: f32, c: f32, policy: &str) -> Value {
    json!({
        "render": { "width": 1024, "height": 768 },
        "raster": { "width": 256, "height": 192 },
        "cameras": [{ "eye": [0, 0, 0], "target": [0, 0, -1], "fov_y_deg": FOV }],
        "textures": [{ "name": "tb", "usage": "diffuse", "procedural": { "generator": "checker" } }],
        "materials": [{ "name": "mirror", "reflective": true },
                      { "name": "b", "textures": { "diffuse": "tb" } }],
        "objects": [
            { "name": "mirror", "material": "mirror", "mesh": { "path": "quad.obj" },
              "transform": { "translate": [0, 0, -a], "scale": [8, 8, 1] } },
            { "name": "b", "material": "b", "mesh": { "path": "quad.obj" },
              "transform": { "translate": [0, 0, c] } }
        ],
        "plan": { "reflections": { "policy": policy } }
    })
}

fn plan_on(dir: &SceneDir, scene: &Value, backend: &Backend) -> Plan {
    let scene = load_scene(&dir.write_scene(scene)).unwrap();
    plan_loaded(&scene, backend, &PlanRun::reproducible()).unwrap()
}

fn plan_cpu(dir: &SceneDir, scene: &Value) -> Plan {
    plan_on(dir, scene, &Backend::Cpu)
}

fn required(plan: &Plan, texture: usize) -> [f64; 2] {
    plan.textures[texture]
        .required
        .expect("a finite requirement")
}

#[test]
fn an_object_seen_only_in_a_flat_mirror_gets_its_mirrored_distance_under_traced() {
    let dir = SceneDir::new();
    for (a, c) in [(4.0, 2.0), (3.0, 6.0)] {
        for backend in backends() {
            let plan = plan_on(&dir, &mirror_scene(a, c, "traced"), &backend);
            let want = pixels_per_unit(H, 2.0 * a + c, FOV) as f64;
            let [w, h] = required(&plan, 0);
            let who = format!("a {a}, c {c}, {}", backend.name());
            assert_close(w, want, 2e-3, &format!("{who}: width"));
            assert_close(h, want, 2e-3, &format!("{who}: height"));
            assert_eq!(plan.textures[0].source, Source::Reflection, "{who}");
            assert_eq!(plan.objects[1].source, Source::Reflection, "{who}");
            assert_eq!(plan.objects[0].source, Source::Direct, "{who}");
            assert!(plan.prepass.tracing.rays > 0, "{who}");
        }
    }
}

#[test]
fn the_paper_heuristics_give_the_screen_and_the_mirror_sizes() {
    let dir = SceneDir::new();
    // screen-cap: a unit quad with unit UVs filling the screen's long side (1024 pixels).
    let plan = plan_cpu(&dir, &mirror_scene(4.0, 2.0, "screen-cap"));
    for r in required(&plan, 0) {
        assert_close(r, 1024.0, 1e-4, "screen-cap");
    }
    assert_eq!(plan.textures[0].source, Source::Reflection);
    assert_eq!(plan.prepass.tracing.rays, 0);
    // largest-mirror: the mirror's own finest pixel, 4 units away.
    let plan = plan_cpu(&dir, &mirror_scene(4.0, 2.0, "largest-mirror"));
    for r in required(&plan, 0) {
        assert_close(
            r,
            pixels_per_unit(H, 4.0, FOV) as f64,
            2e-3,
            "largest-mirror",
        );
    }
}

#[test]
fn a_mirror_reflects_the_same_with_flipped_normals() {
    let dir = SceneDir::new();
    let straight = plan_cpu(&dir, &mirror_scene(4.0, 2.0, "traced"));
    let mut flipped = mirror_scene(4.0, 2.0, "traced");
    flipped["objects"][0]["transform"]["rotate_deg"] = json!([0, 180, 0]);
    let flipped = plan_cpu(&dir, &flipped);
    let [a, b] = [required(&straight, 0), required(&flipped, 0)];
    assert_close(b[0], a[0], 1e-4, "width");
    assert_close(b[1], a[1], 1e-4, "height");
}

#[test]
fn an_object_behind_a_mirror_is_not_in_it() {
    // The quad hangs behind the mirror: the mirror hides it and reflects the other way.
    let dir = SceneDir::new();
    let mut scene = mirror_scene(4.0, 2.0, "traced");
    scene["objects"][1]["transform"]["translate"] = json!([0, 0, -6]);
    let plan = plan_cpu(&dir, &scene);
    assert_eq!(plan.objects[1].source, Source::Unseen);
    assert_eq!(plan.textures[0].source, Source::Unseen);
    assert_eq!([plan.textures[0].width, plan.textures[0].height], [1, 1]);
    // The heuristic cannot tell, and plans it as if reflected.
    scene["plan"]["reflections"]["policy"] = json!("screen-cap");
    assert_eq!(plan_cpu(&dir, &scene).textures[0].width, 1024);
}

#[test]
fn parallel_mirrors_stop_at_the_bounce_limit() {
    let dir = SceneDir::new();
    let mut scene = mirror_scene(4.0, 2.0, "traced");
    scene["raster"] = json!({ "width": 64, "height": 48 });
    // A second mirror 4 units behind the camera faces the first; the quad sits between.
    scene["objects"].as_array_mut().unwrap().push(json!({
        "name": "back mirror", "material": "mirror", "mesh": { "path": "quad.obj" },
        "transform": { "translate": [0, 0, 4], "scale": [8, 8, 1] } }));
    for bounces in [1u64, 2, 40] {
        scene["plan"]["reflections"]["max_bounces"] = json!(bounces);
        let plan = plan_cpu(&dir, &scene);
        let [w, h] = plan
            .prepass
            .raster
            .map(|n| n as u64 + 2 * (n as f64 * 0.05).round() as u64);
        let pixels = w * h;
        // Every pixel sees the front mirror; each bounce is one ray (plus the primary).
        assert!(
            plan.prepass.tracing.rays <= pixels * (bounces + 1),
            "{bounces} bounces: {} rays for {pixels} pixels",
            plan.prepass.tracing.rays
        );
        let text = serde_json::to_string(&plan).unwrap();
        assert!(!text.contains("NaN") && !text.contains("inf"), "{text}");
        // One bounce reaches the quad 2a + c = 10 units away; more find it closer in the
        // mirror-of-mirror images only farther away, so the size stays the one-bounce size.
        let want = pixels_per_unit(H, 10.0, FOV) as f64;
        assert_close(
            required(&plan, 0)[0],
            want,
            5e-3,
            &format!("{bounces} bounces"),
        );
    }
}

#[test]
fn a_bounce_limit_of_zero_is_refused() {
    let dir = SceneDir::new();
    let mut scene = mirror_scene(4.0, 2.0, "traced");
    scene["plan"]["reflections"]["max_bounces"] = json!(0);
    let path = dir.write_scene(&scene);
    let err = load_scene(&path).unwrap_err();
    let text = format!("{err:#}");
    assert!(
        text.contains("scene.json") && text.contains("max_bounces"),
        "{text}"
    );
}

/// An opaque textured quad "a" (side 2) 10 units ahead, behind a textured glass pane "pane"
/// (side 4) 5 units ahead.
fn glass_scene(refraction_blur: f32) -> Value {
    json!({
        "render": { "width": 1024, "height": 768 },
        "raster": { "width": 512, "height": 384 },
        "cameras": [{ "eye": [0, 0, 0], "target": [0, 0, -1], "fov_y_deg": FOV }],
        "textures": [
            { "name": "ta", "usage": "diffuse", "procedural": { "generator": "checker" } },
            { "name": "tp", "usage": "diffuse", "procedural": { "generator": "fbm" } }
        ],
        "materials": [{ "name": "a", "textures": { "diffuse": "ta" } },
                      { "name": "glass", "textures": { "diffuse": "tp" }, "transparent": true }],
        "objects": [
            { "name": "pane", "material": "glass", "mesh": { "path": "quad.obj" },
              "transform": { "translate": [0, 0, -5], "scale": [4, 4, 1] } },
            { "name": "a", "material": "a", "mesh": { "path": "quad.obj" },
              "transform": { "translate": [0, 0, -10], "scale": [2, 2, 1] } }
        ],
        "plan": { "transparency": { "refraction_blur": refraction_blur } }
    })
}

#[test]
fn glass_neither_hides_what_is_behind_it_nor_is_ignored() {
    let dir = SceneDir::new();
    for backend in backends() {
        for blur in [1.0f32, 2.0] {
            let plan = plan_on(&dir, &glass_scene(blur), &backend);
            let who = format!("{}, blur {blur}", backend.name());
            let behind = 2.0 * pixels_per_unit(H, 10.0, FOV) as f64 / blur as f64;
            let pane = 4.0 * pixels_per_unit(H, 5.0, FOV) as f64;
            for (texture, want, source) in
                [(0, behind, Source::Transparent), (1, pane, Source::Direct)]
            {
                let [w, h] = required(&plan, texture);
                assert_close(w, want, 1e-3, &format!("{who}: texture {texture} width"));
                assert_close(h, want, 1e-3, &format!("{who}: texture {texture} height"));
                assert_eq!(plan.textures[texture].source, source, "{who}");
            }
            assert_eq!(plan.objects[1].source, Source::Transparent, "{who}");
        }
    }
}

#[test]
fn a_pane_in_a_reflection_is_planned_and_seen_through() {
    // The mirror scene (mirror 4 ahead, quad "b" 2 behind the camera) with a textured pane
    // 1 behind the camera, between the mirror and "b": the traced rays record the pane at its
    // mirrored distance 2a + 1 and pass it, so "b" keeps 2a + c, divided by the blur factor.
    let dir = SceneDir::new();
    let (a, c) = (4.0f32, 2.0f32);
    for blur in [1.0f32, 2.0] {
        let mut scene = mirror_scene(a, c, "traced");
        scene["textures"].as_array_mut().unwrap().push(
            json!({ "name": "tp", "usage": "diffuse", "procedural": { "generator": "fbm" } }),
        );
        scene["materials"]
            .as_array_mut()
            .unwrap()
            .push(json!({ "name": "glass", "textures": { "diffuse": "tp" }, "transparent": true }));
        scene["objects"].as_array_mut().unwrap().push(json!({
            "name": "pane", "material": "glass", "mesh": { "path": "quad.obj" },
            "transform": { "translate": [0, 0, 1], "scale": [2, 2, 1] }
        }));
        scene["plan"]["transparency"] = json!({ "refraction_blur": blur });
        let plan = plan_cpu(&dir, &scene);
        let who = format!("blur {blur}");
        let behind = pixels_per_unit(H, 2.0 * a + c, FOV) as f64 / blur as f64;
        let pane = 2.0 * pixels_per_unit(H, 2.0 * a + 1.0, FOV) as f64;
        for (texture, want) in [(0, behind), (1, pane)] {
            let [w, h] = required(&plan, texture);
            assert_close(w, want, 2e-3, &format!("{who}: texture {texture} width"));
            assert_close(h, want, 2e-3, &format!("{who}: texture {texture} height"));
            assert_eq!(plan.textures[texture].source, Source::Reflection, "{who}");
        }
        assert_eq!(
            plan.objects[1].source,
            Source::Reflection,
            "{who}: b is seen"
        );
    }
}

/// A flat 64 x 64 terrain (4 x 4 regions, a 513-texel map: the texel cap stays out of the way)
/// seen obliquely, so that regions need different levels, and a glass pane halfway along the
/// view covering its left half.
fn terrain_behind_glass(dir: &SceneDir, pane: bool) -> Value {
    let mut img = image::Rgb32FImage::new(513, 513);
    for p in img.pixels_mut() {
        *p = image::Rgb([0.0; 3]);
    }
    img.save(dir.path("h.exr")).unwrap();
    let mut objects = vec![json!({ "name": "terrain", "material": "ground",
        "terrain": { "heightmap": "h.exr", "size": [64, 64], "height_scale": 1,
                     "regions": [4, 4] } })];
    if pane {
        objects.push(
            json!({ "name": "pane", "material": "glass", "mesh": { "path": "quad.obj" },
            "transform": { "translate": [-10, 20, 35], "rotate_deg": [-30, 0, 0],
                           "scale": [20, 40, 1] } }),
        );
    }
    json!({
        "render": { "width": 800, "height": 600 },
        "raster": { "width": 400, "height": 300 },
        "cameras": [{ "eye": [0, 40, 70], "target": [0, 0, 0], "fov_y_deg": 40 }],
        "materials": [{ "name": "ground" }, { "name": "glass", "transparent": true }],
        "objects": objects,
        // The paper's edge metric: it refines with distance alone, so the view asks for several
        // levels whatever the ground's shape (the test is about glass, not the metric).
        "plan": { "subdivision": { "pixel_error": 4, "metric": "edge" } }
    })
}

#[test]
fn regions_behind_glass_keep_their_levels() {
    let dir = SceneDir::new();
    for backend in backends() {
        let clear = plan_on(&dir, &terrain_behind_glass(&dir, false), &backend);
        let glazed = plan_on(&dir, &terrain_behind_glass(&dir, true), &backend);
        let (a, b) = (&clear.objects[0].regions, &glazed.objects[0].regions);
        let levels = |r: &[lodplan::lod::RegionPlan]| r.iter().map(|r| r.level).collect::<Vec<_>>();
        assert_eq!(levels(a), levels(b), "{}", backend.name());
        let distinct: std::collections::BTreeSet<u32> = levels(a).into_iter().collect();
        assert!(distinct.len() > 1, "the view must ask for several levels");
        let behind = b.iter().filter(|r| r.source == Source::Transparent).count();
        let direct = b.iter().filter(|r| r.source == Source::Direct).count();
        assert!(
            behind > 0 && direct > 0,
            "{behind} regions behind glass, {direct} not"
        );
        assert!(a.iter().all(|r| r.source != Source::Transparent));
        assert_eq!(glazed.objects[1].source, Source::Direct);
    }
}

/// The demo scene with its cameras replaced by `cameras`.
/// The demo seen by `cameras`, its terrain cut by an explicit 8 x 6 grid so that plans of
/// different views compare region by region (the quadtree's case: `tests/partition.rs`).
fn demo_views(dir: &Path, cameras: Value) -> std::path::PathBuf {
    common::demo_with(dir, |scene| {
        scene["cameras"] = cameras.clone();
        scene["objects"][0]["terrain"]["regions"] = json!([8, 6]);
    })
}

fn overview() -> Value {
    json!({ "name": "overview", "eye": [0, 22, 62], "target": [0, 0, 5], "fov_y_deg": 45, "near": 0.1, "far": 1000 })
}

fn closeup() -> Value {
    json!({ "name": "closeup", "eye": [-30, 6, 10], "target": [-4, 2, 30], "fov_y_deg": 30, "near": 0.1, "far": 1000 })
}

fn plan_path(path: &Path) -> Plan {
    plan_loaded(
        &load_scene(path).unwrap(),
        &Backend::Cpu,
        &PlanRun::reproducible(),
    )
    .unwrap()
}

#[test]
fn two_cameras_plan_the_element_wise_maximum_of_each() {
    let dir = tempfile::tempdir().unwrap();
    let a = plan_path(&demo_views(dir.path(), json!([overview()])));
    let b = plan_path(&demo_views(dir.path(), json!([closeup()])));
    let both = plan_path(&demo_views(dir.path(), json!([overview(), closeup()])));
    let mut differ = 0;
    for (t, texture) in both.textures.iter().enumerate() {
        let (ta, tb) = (&a.textures[t], &b.textures[t]);
        assert_eq!(texture.width, ta.width.max(tb.width), "{}", texture.name);
        assert_eq!(texture.height, ta.height.max(tb.height), "{}", texture.name);
        differ += usize::from(ta.width != tb.width);
    }
    let (ra, rb, rboth) = (
        &a.objects[0].regions,
        &b.objects[0].regions,
        &both.objects[0].regions,
    );
    for (r, region) in rboth.iter().enumerate() {
        assert_eq!(region.level, ra[r].level.max(rb[r].level), "region {r}");
        differ += usize::from(ra[r].level != rb[r].level);
    }
    assert!(differ > 3, "the two views must ask for different things");
    assert_eq!(
        both.objects[1].pixels,
        a.objects[1].pixels + b.objects[1].pixels
    );
}

#[test]
fn per_view_reports_each_view_and_a_path_samples_its_keyframes() {
    let dir = tempfile::tempdir().unwrap();
    let single = |camera| plan_path(&demo_views(dir.path(), json!([camera])));
    let (a, b) = (single(overview()), single(closeup()));
    // A path from the overview to the close-up, sampled at its two ends, is those two views.
    let key = |c: Value, time: f32| {
        let mut k = c;
        k.as_object_mut().unwrap().remove("name");
        k["time"] = json!(time);
        k
    };
    let path = common::demo_with(dir.path(), |scene| {
        scene.as_object_mut().unwrap().remove("cameras");
        scene["objects"][0]["terrain"]["regions"] = json!([8, 6]);
        scene["camera_path"] =
            json!({ "keyframes": [key(overview(), 0.0), key(closeup(), 2.0)], "samples": 2 });
    });
    let out = dir.path().join("plan.json");
    let status = std::process::Command::new(env!("CARGO_BIN_EXE_lodplan"))
        .args([
            "plan",
            path.to_str().unwrap(),
            "--backend",
            "cpu",
            "--per-view",
            "--reproducible",
        ])
        .args(["-o", out.to_str().unwrap()])
        .output()
        .unwrap();
    common::assert_success(&status);
    let plan: Plan = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    let views = plan.views.expect("--per-view writes views");
    assert_eq!(views.len(), 2);
    assert_eq!(views[0].camera, "path 0.000 s");
    assert_eq!(views[1].camera, "path 2.000 s");
    for (view, single) in views.iter().zip([&a, &b]) {
        let sizes: Vec<[u32; 2]> = single
            .textures
            .iter()
            .map(|t| [t.width, t.height])
            .collect();
        assert_eq!(view.textures, sizes, "{}", view.camera);
        let levels: Vec<u32> = single.objects[0].regions.iter().map(|r| r.level).collect();
        assert_eq!(view.objects[0].levels, levels, "{}", view.camera);
    }
}

/// A unit sphere of `rings` x `segments` quads (split in two triangles), no UVs: a convex mirror
/// whose smooth normals come from area weighting.
fn sphere_obj(rings: u32, segments: u32) -> String {
    let mut obj = String::from("v 0 1 0\n");
    for r in 1..rings {
        let theta = std::f32::consts::PI * r as f32 / rings as f32;
        for s in 0..segments {
            let phi = std::f32::consts::TAU * s as f32 / segments as f32;
            let (x, y, z) = (
                theta.sin() * phi.cos(),
                theta.cos(),
                theta.sin() * phi.sin(),
            );
            obj += &format!("v {x} {y} {z}\n");
        }
    }
    obj += "v 0 -1 0\n";
    let ring = |r: u32, s: u32| 2 + (r - 1) * segments + s % segments; // OBJ indices from 1
    let bottom = 2 + (rings - 1) * segments;
    for s in 0..segments {
        obj += &format!("f 1 {} {}\n", ring(1, s + 1), ring(1, s));
        for r in 1..rings - 1 {
            let (a, b) = (ring(r, s), ring(r, s + 1));
            let (c, d) = (ring(r + 1, s + 1), ring(r + 1, s));
            obj += &format!("f {a} {b} {c}\nf {a} {c} {d}\n");
        }
        obj += &format!(
            "f {bottom} {} {}\n",
            ring(rings - 1, s),
            ring(rings - 1, s + 1)
        );
    }
    obj
}

#[test]
fn the_renderer_filters_a_convex_mirror_as_the_traced_plan_sizes_it() {
    use lodplan::eval::{bake_texture_set, mse, Renderer, Sampling};
    use lodplan::trace::SceneGeometry;
    // A convex mirror (radius 2, 4 units ahead) shows a checker quad behind the camera shrunk
    // far more than a flat mirror would. The plan sizes the quad's texture from traced ray
    // differentials; the renderer filters by ray cones that a curved mirror widens. If both
    // agree, a texture 4x larger than planned adds nothing the render shows (the extra detail
    // is filtered away), while one 4x smaller visibly blurs.
    let dir = SceneDir::new();
    dir.write("sphere.obj", &sphere_obj(48, 96));
    let scene = json!({
        "render": { "width": 320, "height": 240 },
        "raster": { "width": 160, "height": 120 },
        "cameras": [{ "eye": [0, 0, 0], "target": [0, 0, -1], "fov_y_deg": FOV }],
        "textures": [{ "name": "tb", "usage": "diffuse",
                       "procedural": { "generator": "checker", "params": { "squares": 16 } } }],
        "materials": [{ "name": "mirror", "reflective": true },
                      { "name": "b", "textures": { "diffuse": "tb" } }],
        "objects": [
            { "name": "mirror", "material": "mirror", "mesh": { "path": "sphere.obj" },
              "transform": { "translate": [0, 0, -4], "scale": [2, 2, 2] } },
            { "name": "b", "material": "b", "mesh": { "path": "quad.obj" },
              "transform": { "translate": [0, 0, 2], "scale": [6, 6, 1] } }
        ]
    });
    let scene = load_scene(&dir.write_scene(&scene)).unwrap();
    let plan = plan_loaded(&scene, &Backend::Cpu, &PlanRun::reproducible()).unwrap();
    assert_eq!(plan.textures[0].source, Source::Reflection);
    let planned = [plan.textures[0].width, plan.textures[0].height];
    let geometry = SceneGeometry::build(&scene, &[None, None]).unwrap();
    let render_at = |scale: f32| {
        let sized = [planned.map(|n| ((n as f32 * scale) as u32).max(1))];
        let out = dir.path(&format!("bake-{scale}"));
        let (_, textures) =
            bake_texture_set(&scene, &sized, &out, &mut Default::default(), &|| {}).unwrap();
        Renderer::new(&scene, &geometry, &textures).render(
            &scene.cameras[0],
            scene.render,
            Sampling::MIP_FILTERED,
        )
    };
    let (small, same, large) = (render_at(0.25), render_at(1.0), render_at(4.0));
    let (larger_adds, smaller_loses) = (mse(&same, &large), mse(&small, &large));
    eprintln!("planned {planned:?}: MSE planned vs 4x {larger_adds}, 1/4 vs 4x {smaller_loses}");
    assert!(
        smaller_loses > 1.0,
        "a quarter of the plan blurs: {smaller_loses}"
    );
    // Measured: 1.15 against 71.9 (0.016); with cones that ignore the mirror's curvature the
    // renderer shows the extra detail, 11.8 against 126 (0.093).
    assert!(
        larger_adds < 0.04 * smaller_loses,
        "4x the plan adds detail the renderer shows: {larger_adds} vs {smaller_loses}"
    );
}
