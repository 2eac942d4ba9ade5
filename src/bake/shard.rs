//! Sharded bakes: `lodplan bake --shard K/N` bakes one shard of a plan's table into its own
//! folder of the bake directory, staged and renamed, so a shard killed half way leaves nothing
//! a merge would take; `lodplan merge` checks that every shard is there, from this plan and
//! complete, moves their files into place and writes the manifest: the single-process bake's
//! files, byte for byte (the assembly is the same code, [`super::assemble`]).

use super::part::{bake_part, Fragment};
use super::{BakeSettings, Manifest};
use crate::atomic_file::{write_json, StagedDir};
use crate::lod::{plan_hash, Plan, ShardTable};
use crate::scene::{load_scene, Scene};
use anyhow::{bail, Context, Result};
use std::path::{Path, PathBuf};

/// A shard's description of what it baked, in its folder.
pub const FRAGMENT_FILE: &str = "fragment.json";

/// The folder of shard `k` of `n` in a bake directory.
pub fn shard_dir_name(k: u32, n: u32) -> String {
    format!("shard-{k}-of-{n}")
}

/// The plan's shard table, refused when the plan has none or was changed after sharding.
fn shard_table(plan: &Plan) -> Result<&ShardTable> {
    let table = (plan.shards.as_ref())
        .context("the plan has no shard table: make one with `lodplan plan --shards N`")?;
    let hash = plan_hash(plan);
    if table.plan_hash != hash {
        bail!(
            "the plan's shard table was made for plan {}, but the plan's hash is {hash}: the plan was changed after it was sharded",
            table.plan_hash
        );
    }
    Ok(table)
}

/// Bakes shard `k` of `n` (1-based) of `plan` into `dir/shard-k-of-n/` (with `plan.json` and
/// [`FRAGMENT_FILE`]), replacing an earlier run of the same shard. The layout is the table's;
/// `settings.layout` is ignored.
pub fn bake_shard(
    scene: &Scene,
    plan: &Plan,
    [k, n]: [u32; 2],
    dir: &Path,
    settings: &BakeSettings,
    on_texel_row: &(dyn Fn() + Sync),
) -> Result<Fragment> {
    let table = shard_table(plan)?;
    if n as usize != table.shards.len() || k == 0 || k > n {
        bail!(
            "shard {k}/{n} does not exist: the plan is cut into {} shards (1..={})",
            table.shards.len(),
            table.shards.len()
        );
    }
    let staged = StagedDir::new(&dir.join(shard_dir_name(k, n)), true)?;
    let settings = BakeSettings {
        layout: table.layout,
        ..*settings
    };
    let items = &table.shards[k as usize - 1].items;
    let mut fragment = bake_part(scene, plan, items, staged.path(), &settings, on_texel_row)?;
    fragment.shard = Some([k, n]);
    fragment.scene_file = std::fs::canonicalize(&scene.path).unwrap_or(scene.path.clone());
    // Hashed as `merge` will load it, from the same path, so only an edit changes the hash.
    let as_merged = load_scene(&fragment.scene_file)
        .with_context(|| format!("the scene {}", fragment.scene_file.display()))?;
    fragment.scene_hash = as_merged.content_hash();
    write_json(&staged.path().join("plan.json"), plan)?;
    write_json(&staged.path().join(FRAGMENT_FILE), &fragment)?;
    staged.publish()?;
    Ok(fragment)
}

/// Merges the shards in `dir` into the bake: checks every shard of the plan is there, from the
/// same plan, with every item and file it lists, then moves their files up into `dir`, writes
/// the glTF scene, `plan.json` and (last) `manifest.json`, and removes the shard folders.
/// Returns the manifest, and the plan.
pub fn merge_shards(dir: &Path) -> Result<(Manifest, Plan)> {
    let shards = shard_folders(dir)?;
    let Some((_, first)) = shards.first() else {
        bail!("{} holds no shard folders (shard-K-of-N)", dir.display());
    };
    let plan: Plan = read_json(&first.join("plan.json"))?;
    let table = shard_table(&plan)
        .with_context(|| format!("plan {}", first.join("plan.json").display()))?;
    let n = table.shards.len() as u32;
    let mut problems = Vec::new();
    let mut fragments = Vec::new();
    for k in 1..=n {
        let folder = dir.join(shard_dir_name(k, n));
        match check_shard(&folder, k, n, table) {
            Ok(fragment) => fragments.push(fragment),
            Err(e) => problems.push(format!("shard {k} of {n}: {e:#}")),
        }
    }
    for (name, _) in shards
        .iter()
        .filter(|(name, _)| parse_shard_name(name).map(|kn| kn[1]) != Some(n))
    {
        problems.push(format!(
            "{name} belongs to a bake of another shard count than {n}"
        ));
    }
    if !problems.is_empty() {
        bail!(
            "cannot merge {}:\n  {}\nrerun those shards (lodplan bake --shard K/{n}), then merge again",
            dir.display(),
            problems.join("\n  ")
        );
    }
    let scene_file = &fragments[0].scene_file;
    // (The manifest names the scene as the shards' command line did: the fragments' `scene`.)
    let scene = load_scene(scene_file)
        .with_context(|| format!("the scene the shards baked, {}", scene_file.display()))?;
    plan.check_fits(&scene).with_context(|| {
        format!(
            "the shards' plan does not fit their scene {}",
            scene_file.display()
        )
    })?;
    let hash = scene.content_hash();
    let edited: Vec<String> = (fragments.iter())
        .filter(|f| f.scene_hash != hash || &f.scene_file != scene_file)
        .map(|f| {
            let [k, n] = f.shard.expect("checked");
            format!(
                "shard {k} of {n}: baked from {} with hash {}",
                f.scene_file.display(),
                f.scene_hash
            )
        })
        .collect();
    if !edited.is_empty() {
        bail!(
            "cannot merge {}: the scene {} (or a file it reads) is not what these shards baked (its hash is now {hash}):\n  {}\nrerun those shards on the scene as it is, then merge again",
            dir.display(),
            scene_file.display(),
            edited.join("\n  ")
        );
    }
    for fragment in &fragments {
        let [k, n] = fragment.shard.expect("checked");
        let folder = dir.join(shard_dir_name(k, n));
        for (name, _) in &fragment.files {
            let (from, to) = (folder.join(name), dir.join(name));
            if let Some(parent) = to.parent() {
                std::fs::create_dir_all(parent)
                    .with_context(|| format!("cannot create {}", parent.display()))?;
            }
            // Linked, not moved: until the manifest is written, the shards stay whole, so a
            // merge that stops half way can run again.
            let _ = std::fs::remove_file(&to);
            std::fs::hard_link(&from, &to)
                .or_else(|_| std::fs::copy(&from, &to).map(drop))
                .with_context(|| format!("cannot move {} to {}", from.display(), to.display()))?;
        }
    }
    let manifest = super::assemble::assemble(&scene, &plan, &table.layout, &fragments, dir)?;
    write_json(&dir.join("plan.json"), &plan)?;
    write_json(&dir.join("manifest.json"), &manifest)?;
    for (name, folder) in &shards {
        std::fs::remove_dir_all(folder)
            .with_context(|| format!("cannot remove shard folder {name}"))?;
    }
    remove_stale_staging(dir);
    Ok((manifest, plan))
}

/// Shard `k` of `n`'s fragment, checked against the table: baked from this plan, every item
/// its table entry lists, every file there at the size it wrote.
fn check_shard(folder: &Path, k: u32, n: u32, table: &ShardTable) -> Result<Fragment> {
    let path = folder.join(FRAGMENT_FILE);
    if !path.exists() {
        bail!("missing (no {})", path.display());
    }
    let fragment: Fragment = read_json(&path)?;
    if fragment.plan_hash != table.plan_hash {
        bail!(
            "baked from another plan (hash {}, this bake's {})",
            fragment.plan_hash,
            table.plan_hash
        );
    }
    if fragment.shard != Some([k, n]) || fragment.items != table.shards[k as usize - 1].items {
        bail!("its fragment does not list the items the plan gives shard {k} of {n}");
    }
    for (name, bytes) in &fragment.files {
        let file = folder.join(name);
        match std::fs::metadata(&file) {
            Ok(m) if m.len() == *bytes => {}
            Ok(m) => bail!(
                "{} has {} bytes, its fragment says {bytes}",
                file.display(),
                m.len()
            ),
            Err(_) => bail!("{} is missing", file.display()),
        }
    }
    Ok(fragment)
}

/// The shard folders in `dir`: `(name, [k, n])` by name, with their paths.
fn shard_folders(dir: &Path) -> Result<Vec<(String, PathBuf)>> {
    let entries =
        std::fs::read_dir(dir).with_context(|| format!("cannot read {}", dir.display()))?;
    let mut out: Vec<(String, PathBuf)> = Vec::new();
    for entry in entries.flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        if parse_shard_name(&name).is_some() && entry.path().is_dir() {
            out.push((name, entry.path()));
        }
    }
    out.sort();
    Ok(out)
}

/// `[k, n]` of a folder named `shard-k-of-n`.
fn parse_shard_name(name: &str) -> Option<[u32; 2]> {
    let (k, n) = name.strip_prefix("shard-")?.split_once("-of-")?;
    Some([k.parse().ok()?, n.parse().ok()?])
}

/// Removes what killed shard runs left staged (`.shard-k-of-n.partial-PID`).
fn remove_stale_staging(dir: &Path) {
    for entry in std::fs::read_dir(dir).into_iter().flatten().flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        if name.starts_with(".shard-") && name.contains(".partial-") {
            let _ = std::fs::remove_dir_all(entry.path());
        }
    }
}

fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    serde_json::from_str(&text)
        .with_context(|| format!("{} is not what lodplan wrote", path.display()))
}
