//! Analytic cases of the texture resolution formula, on both backends.

use crate::common;

use common::*;
use lodplan::lod::{plan_loaded, PlanRun};
use lodplan::lod::{Plan, TextureLimit};
use lodplan::prepass::Backend;
use lodplan::scene::{load_scene, Formula};
use serde_json::{json, Value};

const DISTANCE: f32 = 10.0;
const FOV: f32 = 40.0;

fn plan_with(backend: &Backend, scene: &Value, formula: Formula) -> Plan {
    let dir = SceneDir::new();
    let mut scene = load_scene(&dir.write_scene(scene)).unwrap();
    scene.plan.formula = formula;
    // The formula's own sizes, not the mip-filtered target's rounding onto the reference's chain.
    scene.plan.mip_chain = Some(false);
    plan_loaded(&scene, backend, &PlanRun::reproducible()).unwrap()
}

/// Texels that one repetition of the UV square needs on a fronto-parallel quad of side `size`.
fn facing_requirement(size: f32) -> f64 {
    (size * pixels_per_unit(768.0, DISTANCE, FOV)) as f64
}

fn required(plan: &Plan) -> [f64; 2] {
    plan.textures[0].required.expect("finite requirement")
}

#[test]
fn facing_quad_gets_one_texel_per_rendered_pixel() {
    for backend in backends() {
        let plan = plan_with(
            &backend,
            &quad_scene(DISTANCE, 4.0, FOV, json!({}), [0.0; 3]),
            Formula::Isotropic,
        );
        let want = facing_requirement(4.0);
        let [w, h] = required(&plan);
        assert_close(w, want, 1e-4, "width");
        assert_close(h, want, 1e-4, "height");
        assert_eq!(
            plan.textures[0].width,
            want.ceil() as u32,
            "{}",
            backend.name()
        );
        assert_eq!(plan.textures[0].height, want.ceil() as u32);
    }
}

#[test]
fn tiling_divides_the_requirement_per_axis() {
    for backend in backends() {
        let base = facing_requirement(4.0);
        let tiled = plan_with(
            &backend,
            &quad_scene(DISTANCE, 4.0, FOV, json!({"scale": [4, 4]}), [0.0; 3]),
            Formula::Isotropic,
        );
        let [w, h] = required(&tiled);
        assert_close(w, base / 4.0, 1e-4, "tiled width");
        assert_close(h, base / 4.0, 1e-4, "tiled height");
        // Stretched UVs (the paper's Fig. 4) give a stretched texture.
        let stretched = plan_with(
            &backend,
            &quad_scene(DISTANCE, 4.0, FOV, json!({"scale": [4, 1]}), [0.0; 3]),
            Formula::Isotropic,
        );
        let [w, h] = required(&stretched);
        assert_close(w, base / 4.0, 1e-4, "stretched width");
        assert_close(h, base, 1e-4, "stretched height");
    }
}

#[test]
fn rotated_uvs_need_the_same_size_but_fool_the_paper_formula() {
    for backend in backends() {
        let base = facing_requirement(4.0);
        for angle in [30.0, 45.0, 90.0] {
            let uv = json!({ "rotation_deg": angle });
            let plan = plan_with(
                &backend,
                &quad_scene(DISTANCE, 4.0, FOV, uv.clone(), [0.0; 3]),
                Formula::Isotropic,
            );
            let [w, h] = required(&plan);
            assert_close(
                w,
                base,
                1e-4,
                &format!("isotropic width at {angle} degrees"),
            );
            assert_close(
                h,
                base,
                1e-4,
                &format!("isotropic height at {angle} degrees"),
            );
        }
        let paper_45 = plan_with(
            &backend,
            &quad_scene(DISTANCE, 4.0, FOV, json!({"rotation_deg": 45}), [0.0; 3]),
            Formula::Paper,
        );
        let [w, _] = required(&paper_45);
        assert_close(w, base * 2f64.sqrt(), 1e-4, "paper formula at 45 degrees");
        // At 90 degrees du/dx = dv/dy = 0: the paper's requirement is infinite, capped by max_size
        // (under a reference as large: a plan never passes its reference).
        let mut at_90 = quad_scene(DISTANCE, 4.0, FOV, json!({"rotation_deg": 90}), [0.0; 3]);
        at_90["plan"] = json!({ "procedural_reference_size": 16384 });
        let paper_90 = plan_with(&backend, &at_90, Formula::Paper);
        let t = &paper_90.textures[0];
        assert_eq!(t.required, None);
        assert_eq!((t.width, t.height), (16384, 16384));
        assert_eq!(t.limited_by, Some(TextureLimit::MaxSize));
        // Without 90-degree symmetry (89 degrees) the paper's answer is merely huge.
        let paper_80 = plan_with(
            &backend,
            &quad_scene(DISTANCE, 4.0, FOV, json!({"rotation_deg": 80}), [0.0; 3]),
            Formula::Paper,
        );
        let [w, _] = required(&paper_80);
        assert_close(
            w,
            base / 80f64.to_radians().cos(),
            1e-3,
            "paper formula at 80 degrees",
        );
    }
}

#[test]
fn tilting_foreshortens_only_the_tilted_axis() {
    // Turning the quad about its vertical axis by `tilt` brings its near edge to depth
    // Z = d - (size / 2) sin(tilt). There the projection x/z of the tilted axis changes at
    // d cos(tilt) / Z^2 per unit, the untilted axis at 1 / Z: the most demanding pixel needs
    // cos(tilt) (d / Z)^2 of the facing width and d / Z of the facing height.
    let (distance, fov, size) = (200.0f64, 0.5, 1.5);
    for backend in backends() {
        let facing = plan_with(
            &backend,
            &quad_scene(distance as f32, size as f32, fov, json!({}), [0.0; 3]),
            Formula::Isotropic,
        );
        let [w0, h0] = required(&facing);
        for tilt in [30.0f64, 60.0, 80.0] {
            let tilted = plan_with(
                &backend,
                &quad_scene(
                    distance as f32,
                    size as f32,
                    fov,
                    json!({}),
                    [0.0, tilt as f32, 0.0],
                ),
                Formula::Isotropic,
            );
            let [w, h] = required(&tilted);
            let near = distance / (distance - 0.5 * size * tilt.to_radians().sin());
            let what = format!("{} tilt {tilt}", backend.name());
            assert_close(
                w,
                w0 * tilt.to_radians().cos() * near * near,
                1e-3,
                &format!("{what}: tilted axis"),
            );
            assert_close(h, h0 * near, 1e-3, &format!("{what}: untilted axis"));
        }
    }
}

#[test]
fn bias_rounding_and_clamps_apply_after_the_requirement() {
    let dir = SceneDir::new();
    let mut scene = quad_scene(DISTANCE, 4.0, FOV, json!({}), [0.0; 3]);
    scene["textures"][0]["usage"] = json!("bump");
    scene["plan"] = json!({ "power_of_two": true, "max_size": 512 });
    let loaded = load_scene(&dir.write_scene(&scene)).unwrap();
    let plan = plan_loaded(&loaded, &Backend::Cpu, &PlanRun::reproducible()).unwrap();
    let t = &plan.textures[0];
    // About 422 texels; bump adds a level (844), rounding up gives 1024, over max_size.
    let base = facing_requirement(4.0);
    assert!(base > 256.0 && base < 512.0, "{base}");
    assert_eq!(t.bias, 1);
    assert_eq!((t.width, t.height), (512, 512));
    assert_eq!(t.limited_by, Some(TextureLimit::MaxSize));

    scene["objects"][0]["transform"]["scale"] = json!([0.5, 0.5, 1]);
    let loaded = load_scene(&dir.write_scene(&scene)).unwrap();
    let plan = plan_loaded(&loaded, &Backend::Cpu, &PlanRun::reproducible()).unwrap();
    let want = (facing_requirement(0.5) * 2.0).ceil() as u32;
    assert_eq!(plan.textures[0].width, want.next_power_of_two());
    assert_eq!(plan.textures[0].limited_by, None);
}
