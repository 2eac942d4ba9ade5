//! Sharded bakes (`plan --shards`, `bake --shard K/N`, `merge`) on the demo scene: the merged
//! bake is the single-process bake byte for byte, and a merge refuses what is missing, foreign
//! or incomplete by name.

use crate::common;
use lodplan::bake::Manifest;
use std::path::{Path, PathBuf};
use std::process::Output;

fn lodplan(args: &[&str]) -> Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_lodplan"))
        .args(args)
        .output()
        .unwrap()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Plans `scene` cut into `count` shards of tiles `tile_leaves` leaves across, into `plan`.
fn sharded_plan(scene: &Path, plan: &Path, count: u32, extra: &[&str]) {
    let count = count.to_string();
    let mut args = vec!["plan", s(scene), "--backend", "cpu", "--reproducible"];
    args.extend(["--shards", &count, "--tile-leaves", "8", "-o", s(plan)]);
    args.extend_from_slice(extra);
    common::assert_success(&lodplan(&args));
}

fn bake_shard(scene: &Path, plan: &Path, out: &Path, shard: &str) -> Output {
    lodplan(&[
        "bake",
        s(scene),
        "--plan",
        s(plan),
        "--shard",
        shard,
        "--out",
        s(out),
        "--reproducible",
    ])
}

/// The single-process bake of `plan`, the peer every sharded bake is held to.
fn bake_whole(scene: &Path, plan: &Path, out: &Path) {
    common::assert_success(&lodplan(&[
        "bake",
        s(scene),
        "--plan",
        s(plan),
        "--out",
        s(out),
        "--reproducible",
    ]));
}

fn assert_same_tree(a: &Path, b: &Path) {
    let (ta, tb) = (common::tree(a), common::tree(b));
    let names = |t: &[(PathBuf, Vec<u8>)]| t.iter().map(|(p, _)| p.clone()).collect::<Vec<_>>();
    assert_eq!(names(&ta), names(&tb), "the same files");
    for ((name, x), (_, y)) in ta.iter().zip(&tb) {
        assert!(x == y, "{} differs", name.display());
    }
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// `lodplan merge out` fails, and its error names every one of `wanted`.
fn assert_merge_refused(out: &Path, wanted: &[&str]) {
    let merged = lodplan(&["merge", s(out)]);
    let message = stderr(&merged);
    assert!(!merged.status.success(), "merge accepted: {message}");
    assert!(
        wanted.iter().all(|w| message.contains(w)),
        "want {wanted:?}: {message}"
    );
}

#[test]
fn three_shards_merge_into_the_single_process_bake_byte_for_byte() {
    let dir = tempfile::tempdir().unwrap();
    let scene = common::demo_with(dir.path(), |_| {});
    let plan = dir.path().join("plan.json");
    sharded_plan(&scene, &plan, 3, &[]);
    let single = dir.path().join("single");
    bake_whole(&scene, &plan, &single);
    let sharded = dir.path().join("sharded");
    for k in 1..=3 {
        common::assert_success(&bake_shard(&scene, &plan, &sharded, &format!("{k}/3")));
    }
    common::assert_success(&lodplan(&["merge", s(&sharded)]));
    assert_same_tree(&single, &sharded);
    let m = Manifest::load(&sharded).unwrap();
    let terrain = &m.objects[0];
    assert_eq!(m.tile_leaves, Some(8));
    assert!(terrain.tiles.len() > 3, "{} tiles", terrain.tiles.len());
    let uniform = terrain.uniform.as_ref().unwrap();
    assert_eq!(
        uniform.tiles.len(),
        16,
        "the 32x32 leaf grid in 8x8-leaf tiles"
    );
    // Every shard had work: the table balances 16 + some planned tiles and the textures.
    let plan: lodplan::lod::Plan =
        serde_json::from_str(&std::fs::read_to_string(&plan).unwrap()).unwrap();
    let shards = &plan.shards.as_ref().unwrap().shards;
    assert!(shards.iter().all(|s| !s.items.is_empty()));
    // The shards' progress bars count the whole bake's texel rows between them.
    let rows: u64 = (1..=3)
        .map(|k| plan.procedural_texel_rows(Some([k, 3])))
        .sum();
    assert_eq!(rows, plan.procedural_texel_rows(None));
    assert!(rows > 0, "the demo synthesizes textures");
}

#[test]
fn merge_names_missing_and_foreign_shards_and_a_shard_refuses_an_edited_plan() {
    let dir = tempfile::tempdir().unwrap();
    let scene = common::demo_with(dir.path(), |_| {});
    let (plan, other) = (dir.path().join("plan.json"), dir.path().join("other.json"));
    sharded_plan(&scene, &plan, 2, &[]);
    sharded_plan(&scene, &other, 2, &["--pixel-error", "8"]);
    let out = dir.path().join("bake");
    common::assert_success(&bake_shard(&scene, &plan, &out, "1/2"));
    assert_merge_refused(&out, &["shard 2 of 2: missing"]);
    common::assert_success(&bake_shard(&scene, &other, &out, "2/2"));
    assert_merge_refused(&out, &["shard 2 of 2: baked from another plan"]);
    assert!(
        !out.join("manifest.json").exists(),
        "a refused merge writes no manifest"
    );
    // A plan changed after it was sharded: its table's hash no longer matches.
    let mut edited: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&plan).unwrap()).unwrap();
    let level = &mut edited["objects"][0]["regions"][0]["level"];
    *level = (level.as_u64().unwrap() + 1).into();
    let edited_path = dir.path().join("edited.json");
    std::fs::write(&edited_path, edited.to_string()).unwrap();
    let refused = bake_shard(&scene, &edited_path, &out, "1/2");
    assert!(!refused.status.success());
    assert!(
        stderr(&refused).contains("changed after it was sharded"),
        "{}",
        stderr(&refused)
    );
    let wrong_count = bake_shard(&scene, &plan, &out, "1/3");
    assert!(
        stderr(&wrong_count).contains("cut into 2 shards"),
        "{}",
        stderr(&wrong_count)
    );
}

/// Shards baked before their scene or one of its input files was edited are refused by
/// `merge` (a hash of the scene as loaded and of every image it reads, not only the plan's):
/// an edited height map, then an edited scene file; the shards rebaked on the scene as it is
/// merge. Before, both edits merged silently.
#[test]
fn merge_refuses_shards_of_a_scene_edited_since_they_were_baked() {
    let dir = tempfile::tempdir().unwrap();
    let heights = dir.path().join("heights.png");
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    std::fs::copy(root.join("terrain_fixtures/topobathy.png"), &heights).unwrap();
    let scene = common::demo_with(dir.path(), |s| {
        s["objects"][0]["terrain"]["heightmap"] = heights.to_str().unwrap().into();
    });
    let plan = dir.path().join("plan.json");
    sharded_plan(&scene, &plan, 2, &[]);
    let out = dir.path().join("bake");
    let bake_both = || {
        for shard in ["1/2", "2/2"] {
            common::assert_success(&bake_shard(&scene, &plan, &out, shard));
        }
    };
    bake_both();
    // One height sample nudged: the plan still fits, the scene JSON is the same.
    let mut map = image::open(&heights).unwrap().to_luma16();
    let p = map.get_pixel_mut(10, 10);
    p.0[0] = p.0[0].wrapping_add(1);
    map.save(&heights).unwrap();
    assert_merge_refused(
        &out,
        &[
            "is not what these shards baked",
            "shard 1 of 2",
            "shard 2 of 2",
        ],
    );
    bake_both();
    let mut edited: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&scene).unwrap()).unwrap();
    edited["objects"][1]["transform"]["translate"][0] = 0.125.into();
    std::fs::write(&scene, edited.to_string()).unwrap();
    assert_merge_refused(&out, &["is not what these shards baked"]);
    assert!(!out.join("manifest.json").exists());
    bake_both();
    common::assert_success(&lodplan(&["merge", s(&out)]));
}

/// What a shard killed half way leaves (its staging folder, never renamed) and a shard folder
/// whose file was cut short are both refused by name; rerunning the shard completes the bake.
#[test]
fn a_killed_shard_leaves_nothing_a_merge_takes_and_a_rerun_completes_it() {
    let dir = tempfile::tempdir().unwrap();
    let scene = common::demo_with(dir.path(), |_| {});
    let plan = dir.path().join("plan.json");
    sharded_plan(&scene, &plan, 2, &["--no-uniform"]);
    let out = dir.path().join("bake");
    for k in ["1/2", "2/2"] {
        common::assert_success(&bake_shard(&scene, &plan, &out, k));
    }
    let shard2 = out.join("shard-2-of-2");
    // Killed: the staging folder holds some of the shard's files and no published folder.
    let staging = out.join(".shard-2-of-2.partial-4242");
    std::fs::rename(&shard2, &staging).unwrap();
    std::fs::remove_file(staging.join("fragment.json")).unwrap();
    assert_merge_refused(&out, &["shard 2 of 2: missing"]);
    // Cut short: a published shard whose file lost its tail.
    common::assert_success(&bake_shard(&scene, &plan, &out, "2/2"));
    let fragment: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(shard2.join("fragment.json")).unwrap())
            .unwrap();
    let file = fragment["files"][0][0].as_str().unwrap();
    let bytes = std::fs::read(shard2.join(file)).unwrap();
    std::fs::write(shard2.join(file), &bytes[..bytes.len() / 2]).unwrap();
    assert_merge_refused(&out, &["shard 2 of 2", file]);
    // The rerun replaces the shard; the merge completes and cleans up.
    common::assert_success(&bake_shard(&scene, &plan, &out, "2/2"));
    common::assert_success(&lodplan(&["merge", s(&out)]));
    let single = dir.path().join("single");
    bake_whole(&scene, &plan, &single);
    assert_same_tree(&single, &out);
}

/// One shard killed outright (SIGKILL) at 20 points over its run: its folder is each time
/// absent or complete, byte for byte; `merge` refuses the set while it is absent, naming it; a
/// rerun completes it and the merge is the single-process bake.
#[test]
fn a_shard_killed_at_twenty_points_is_absent_or_complete_and_a_rerun_completes_the_bake() {
    let dir = tempfile::tempdir().unwrap();
    let scene = common::demo_with(dir.path(), |_| {});
    let plan = dir.path().join("plan.json");
    sharded_plan(&scene, &plan, 2, &["--no-uniform"]);
    let reference = dir.path().join("reference");
    let start = std::time::Instant::now();
    common::assert_success(&bake_shard(&scene, &plan, &reference, "2/2"));
    let whole = start.elapsed();
    let want = common::tree(&reference.join("shard-2-of-2"));
    let out = dir.path().join("bake");
    common::assert_success(&bake_shard(&scene, &plan, &out, "1/2"));
    let shard2 = out.join("shard-2-of-2");
    let mut absent = 0;
    let command = || {
        let mut c = std::process::Command::new(env!("CARGO_BIN_EXE_lodplan"));
        c.args(["bake", s(&scene), "--plan", s(&plan), "--shard", "2/2"]);
        c.args(["--out", s(&out), "--reproducible"]);
        c
    };
    let finished = common::kill_at_points(command, whole, 20, |point| {
        if shard2.exists() {
            assert!(
                common::tree(&shard2) == want,
                "kill point {point}: a partial shard"
            );
            std::fs::remove_dir_all(&shard2).unwrap();
        } else {
            absent += 1;
            if absent == 1 {
                assert_merge_refused(&out, &["shard 2 of 2: missing"]);
            }
        }
    });
    assert!(
        finished < 20 && absent > 0,
        "no kill landed before the shard finished"
    );
    common::assert_success(&bake_shard(&scene, &plan, &out, "2/2"));
    common::assert_success(&lodplan(&["merge", s(&out)]));
    let single = dir.path().join("single");
    bake_whole(&scene, &plan, &single);
    assert_same_tree(&single, &out);
}

/// The Slurm reference engine: `scripts/slurm/submit` runs the shards as a job array and the
/// merge after them on the cluster `SLURM_CONF` names (`./scripts/test` starts a one-machine
/// cluster as root: `scripts/slurm/start-local-cluster`); the merged bake is the
/// single-process one, byte for byte.
#[test]
fn a_slurm_job_array_bakes_the_demo_as_one_process_would() {
    let ready = std::env::var_os("SLURM_CONF").is_some()
        && std::process::Command::new("sinfo")
            .arg("-h")
            .output()
            .is_ok_and(|o| o.status.success());
    if !ready {
        assert!(
            std::env::var_os("LODPLAN_REQUIRE_SLURM").is_none(),
            "LODPLAN_REQUIRE_SLURM is set but no Slurm cluster answers (SLURM_CONF, sinfo)"
        );
        eprintln!("skipped: no Slurm cluster (scripts/slurm/start-local-cluster)");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let scene = common::demo_with(dir.path(), |_| {});
    let plan = dir.path().join("plan.json");
    sharded_plan(&scene, &plan, 4, &[]);
    let sharded = dir.path().join("sharded");
    let submit = Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/slurm/submit");
    let result = std::process::Command::new(submit)
        .env("LODPLAN", env!("CARGO_BIN_EXE_lodplan"))
        .args(["--wait", s(&scene), s(&plan), s(&sharded), "--reproducible"])
        .output()
        .unwrap();
    common::assert_success(&result);
    let logs = dir.path().join("sharded.slurm-logs");
    let count = std::fs::read_dir(&logs).unwrap().count();
    assert_eq!(count, 5, "four shard tasks and the merge ran under Slurm");
    let single = dir.path().join("single");
    bake_whole(&scene, &plan, &single);
    assert_same_tree(&single, &sharded);
}

/// A change to a plan file's JSON.
type Edit = dyn Fn(&mut serde_json::Value);

/// `bake --plan` checks the plan file against the scene before baking anything: a file that is
/// not a plan, a plan of another scene, and a plan whose regions do not tile the leaf grid are
/// refused with the file named, and no bake folder is written.
#[test]
fn a_plan_file_that_does_not_fit_the_scene_is_refused_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let scene = common::demo_with(dir.path(), |_| {});
    let plan = dir.path().join("plan.json");
    common::assert_success(&lodplan(&[
        "plan",
        s(&scene),
        "--backend",
        "cpu",
        "--reproducible",
        "-o",
        s(&plan),
    ]));
    let good: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&plan).unwrap()).unwrap();
    let edits: [(&str, &Edit); 4] = [
        ("is not a lodplan plan", &|p| {
            *p = serde_json::json!({ "plan": 1 })
        }),
        ("its objects are", &|p| {
            p["objects"][0]["name"] = "elsewhere".into()
        }),
        ("overlaps an earlier region", &|p| {
            p["objects"][0]["regions"][1]["leaves"] =
                p["objects"][0]["regions"][0]["leaves"].clone()
        }),
        ("past max_level", &|p| {
            p["objects"][0]["regions"][0]["level"] = 99.into()
        }),
    ];
    for (want, edit) in edits {
        let mut bad = good.clone();
        edit(&mut bad);
        let path = dir.path().join("bad.json");
        std::fs::write(&path, bad.to_string()).unwrap();
        let out = dir.path().join("bake");
        let refused = lodplan(&["bake", s(&scene), "--plan", s(&path), "--out", s(&out)]);
        assert!(!refused.status.success(), "{want}");
        let message = stderr(&refused);
        assert!(
            message.contains(want) && message.contains("bad.json"),
            "{want}: {message}"
        );
        assert!(!out.exists(), "{want}: nothing written");
    }
}
