//! `--budget-mb`: the plan with the least predicted error that fits, refused below the smallest
//! plan, bit for bit the same whatever the threads.

use crate::common::*;
use lodplan::lod::{Plan, Planner};
use lodplan::prepass::BackendChoice;
use lodplan::scene::load_scene;
use serde_json::{json, Value};
use std::path::Path;

fn plan_with(scene: &Path, budget: Option<u64>) -> Plan {
    let scene = load_scene(scene).unwrap();
    Planner::open(BackendChoice::Cpu)
        .unwrap()
        .reproducible(true)
        .budget_bytes(budget)
        .plan(&scene)
        .unwrap_or_else(|e| panic!("{e:#}"))
}

fn sizes(plan: &Plan) -> Vec<[u32; 2]> {
    plan.textures.iter().map(|t| [t.width, t.height]).collect()
}

/// A quad filling most of the view, and beside it one a tenth its size (100x fewer pixels)
/// that shows a twentieth of its texture, so that both textures need the same size.
fn two_textures() -> (SceneDir, std::path::PathBuf) {
    let dir = SceneDir::new();
    let mut scene = quad_scene(3.0, 2.0, 40.0, json!({}), [0.0; 3]);
    add_second_quad(
        &mut scene,
        "small",
        json!({ "translate": [1.3, 0, 0], "scale": [0.1, 0.1, 1] }),
    );
    scene["materials"][1]["uv_transform"] = json!({ "scale": [0.05, 0.05] });
    let path = dir.write_scene(&scene);
    (dir, path)
}

#[test]
fn the_texture_seen_by_more_pixels_keeps_its_size() {
    let (_dir, scene) = two_textures();
    let free = plan_with(&scene, None);
    let [big, small] = [&free.textures[0], &free.textures[1]];
    assert!(
        big.pixels > 80 * small.pixels,
        "{} vs {} pixels",
        big.pixels,
        small.pixels
    );
    let ratio = big.width as f64 / small.width as f64;
    assert!(
        (0.8..1.25).contains(&ratio),
        "both need one size: {} vs {}",
        big.width,
        small.width
    );
    let need = big.bytes + small.bytes;
    let fitted = plan_with(&scene, Some(need * 6 / 10));
    let report = fitted.budget.as_ref().unwrap();
    assert!(report.planned_bytes <= need * 6 / 10);
    assert_eq!(
        sizes(&fitted)[0],
        [big.width, big.height],
        "the big quad's texture kept"
    );
    assert!(
        fitted.textures[1].bytes < small.bytes,
        "the small quad's texture shrinks"
    );
    assert_eq!(report.given_up.len(), 1);
    assert_eq!(report.given_up[0].item, "t2");
    assert!(report.predicted_error > 0.0);
}

/// A budget the plan meets changes nothing; a budget equal to a budget plan's memory selects
/// that plan; one byte less than the need gives something up; less budget never predicts less
/// error.
#[test]
fn budget_boundaries_are_exact() {
    let dir = tempfile::tempdir().unwrap();
    let demo = demo_with(dir.path(), |_| {});
    let free = plan_with(&demo, None);
    let need = plan_with(&demo, Some(u64::MAX)).budget.unwrap().need_bytes;
    let at_need = plan_with(&demo, Some(need));
    assert_eq!(at_need.budget.as_ref().unwrap().given_up, []);
    assert_eq!(
        Plan {
            budget: None,
            ..at_need
        },
        free,
        "a budget equal to the need is the unconstrained plan"
    );
    let under = plan_with(&demo, Some(need - 1));
    assert!(!under.budget.as_ref().unwrap().given_up.is_empty());
    let mut last_error = 0.0;
    for percent in [90, 50, 25, 10] {
        let plan = plan_with(&demo, Some(need * percent / 100));
        let report = plan.budget.clone().unwrap();
        assert!(report.planned_bytes <= need * percent / 100, "{percent} %");
        assert!(
            report.predicted_error >= last_error,
            "{percent} %: less budget, less error"
        );
        last_error = report.predicted_error;
        let again = plan_with(&demo, Some(report.planned_bytes));
        assert_eq!(
            again.textures, plan.textures,
            "{percent} %: its own memory selects it"
        );
        assert_eq!(again.objects, plan.objects, "{percent} %");
    }
}

/// Below the smallest plan: refused with that minimum named, no plan file and no bake folder.
#[test]
fn a_budget_below_the_smallest_plan_is_refused_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let demo = demo_with(dir.path(), |_| {});
    let plan_file = dir.path().join("plan.json");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_lodplan"))
        .args([
            "plan",
            demo.to_str().unwrap(),
            "--backend",
            "cpu",
            "--budget-mb",
            "0.001",
        ])
        .arg("-o")
        .arg(&plan_file)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("below the smallest plan") && err.contains("MB"),
        "{err}"
    );
    assert!(!plan_file.exists());
    let bake_dir = dir.path().join("bake");
    let out = bake_cpu(&demo, &bake_dir, &["--budget-mb", "0.001"]);
    assert!(!out.status.success());
    assert!(!bake_dir.exists(), "no bake folder");
    let out = bake_cpu(&demo, &bake_dir, &["--budget-mb=-3"]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("--budget-mb must be a positive"));
}

/// The same scene and budget give the same plan on one thread and on all of them, and a bake
/// follows it.
#[test]
fn a_budget_plan_is_the_same_on_any_number_of_threads() {
    let dir = tempfile::tempdir().unwrap();
    // The supersampled target steps one axis at a time: the most steps to order. A tenth of the
    // need takes steps off textures and regions both (measured: 3 textures and 33 regions, 62
    // steps; at a third, texture steps alone).
    let demo = demo_with(dir.path(), |s| {
        s["plan"]["target"] = json!("supersampled");
    });
    let need = plan_with(&demo, Some(u64::MAX)).budget.unwrap().need_bytes;
    let budget = Some(need / 10);
    let all = plan_with(&demo, budget);
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap()
        .install(|| plan_with(&demo, budget));
    assert_eq!(all.textures, one.textures);
    assert_eq!(all.objects, one.objects);
    assert_eq!(all.budget, one.budget);
    let given_up = &all.budget.as_ref().unwrap().given_up;
    let regions = given_up.iter().filter(|g| g.item.contains('#')).count();
    assert!(
        given_up.len() > 10 && regions > 0 && regions < given_up.len(),
        "{} items given up, {regions} of them regions",
        given_up.len()
    );
    let out = dir.path().join("bake");
    let mb = format!("{}", need as f64 / 10.0 / 1e6);
    assert_success(&bake_cpu(
        &demo,
        &out,
        &["--budget-mb", &mb, "--reproducible"],
    ));
    let baked: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("plan.json")).unwrap()).unwrap();
    assert!(
        baked["budget"]["planned_bytes"].as_u64().unwrap() <= (need as f64 / 10.0).round() as u64
    );
}

/// `compare --budgets`: per budget the budget plan, measured, is no worse than either baseline
/// at the same memory on the demo, its predicted error ranks the plans as the images do, and
/// the chart is written.
#[test]
fn compare_measures_the_budget_series_against_its_baselines() {
    let dir = tempfile::tempdir().unwrap();
    // At the default 1 px: at the suite's 4 px the terrain's own error swamps what the
    // budget's texture steps change (measured: MSE 42.33 at half the need, 42.41 at all of it).
    let demo = demo_with(dir.path(), |s| {
        s["render"] = json!({ "width": 320, "height": 180 });
        s["plan"]["procedural_reference_size"] = json!(256);
        s["plan"]["subdivision"]["pixel_error"] = json!(1.0);
    });
    let need = plan_with(&demo, Some(u64::MAX)).budget.unwrap().need_bytes as f64 / 1e6;
    let budgets = budgets_of(need, &[0.2, 0.5, 1.0]);
    let out = dir.path().join("cmp");
    let extra = ["--pixel-errors", "4", "--hausdorff-samples", "20000"];
    assert_budget_beats_baselines(&demo, &out, &budgets, &extra, 0.9);
    for ext in ["png", "svg"] {
        assert!(out.join(format!("error_vs_budget.{ext}")).is_file());
    }
    let report = std::fs::read_to_string(out.join("compare.md")).unwrap();
    assert!(report.contains("Spearman's rho"), "{report}");
}
