//! From the prepass's footprints to the plan: per view what every texture and region asks, their
//! element-wise maximum over views (so a multi-view plan is exactly the maximum of the
//! single-view plans), then every texture's size and every terrain's regions and levels.

use super::levels::{leaf_needs, object_footprints, region_levels, RegionFootprint};
use super::partition::choose_partition;
use super::plan::{
    ObjectCap, ObjectPlan, Plan, PrepassInfo, TextureLimit, TexturePlan, Totals, ViewObject,
    ViewPlan, Visibility,
};
use super::size::plan_texture;
use super::texture::{texture_requirements, Requirement};
use crate::prepass::{Footprints, PrepassOutput};
use crate::scene::{Geometry, Scene};
use crate::terrain::{Partition, Regions};

/// What one view (or several, merged) asks of every texture and every object's regions.
#[derive(Debug, Clone)]
struct Requirements {
    textures: Vec<Option<Requirement>>,
    objects: Vec<Vec<RegionFootprint>>,
}

impl Requirements {
    fn of_view(scene: &Scene, view: &[Footprints]) -> Self {
        Self {
            textures: texture_requirements(scene, view, scene.plan.formula),
            objects: object_footprints(scene, view),
        }
    }

    /// The element-wise maximum: every texture's larger size, every region's finer footprint.
    fn max(self, other: &Self) -> Self {
        Self {
            textures: (self.textures.iter().zip(&other.textures))
                .map(|(&a, &b)| Requirement::max(a, b))
                .collect(),
            objects: (self.objects.iter().zip(&other.objects))
                .map(|(a, b)| a.iter().zip(b).map(|(x, y)| x.merge(*y)).collect())
                .collect(),
        }
    }

    fn textures(&self, scene: &Scene) -> Vec<TexturePlan> {
        scene
            .textures
            .iter()
            .zip(&self.textures)
            .map(|(texture, &req)| plan_texture(texture, req, &scene.plan))
            .collect()
    }

    /// The objects' plans; `textures` (from [`Self::textures`]) tells which reached `max_size`.
    /// A terrain's regions are `partitions[o]` when given (a view's levels on the merged
    /// plan's regions), else its own: the quadtree its leaves ask for, or the given ones.
    fn objects(
        &self,
        scene: &Scene,
        textures: &[TexturePlan],
        partitions: Option<&[Option<Partition>]>,
    ) -> Vec<ObjectPlan> {
        let settings = &scene.plan.subdivision;
        scene
            .objects
            .iter()
            .zip(&self.objects)
            .enumerate()
            .map(|(index, (o, leaves))| {
                let whole = leaves
                    .iter()
                    .fold(RegionFootprint::UNSEEN, |a, b| a.merge(*b));
                let (leaf_grid, regions) = match &o.geometry {
                    Geometry::Terrain(t) => {
                        let needs = leaf_needs(t, leaves);
                        let partition =
                            match (partitions.and_then(|p| p[index].clone()), &t.regions) {
                                (Some(merged), _) => merged,
                                (None, Regions::Given(given)) => {
                                    assert_eq!(
                                        given.leaves, t.leaves,
                                        "terrain {:?}: given regions must tile its leaf grid",
                                        o.name
                                    );
                                    given.clone()
                                }
                                (None, Regions::Quadtree) => choose_partition(t, &needs, settings),
                            };
                        let regions = region_levels(t, &partition, &needs, settings);
                        (Some(partition.leaves), regions)
                    }
                    Geometry::Mesh(_) => (None, Vec::new()),
                };
                let slots = &scene.materials[o.material].slots;
                let at_cap = if slots
                    .values()
                    .any(|&t| textures[t].limited_by == Some(TextureLimit::MaxSize))
                {
                    Some(ObjectCap::MaxSize)
                } else if regions
                    .iter()
                    .any(|r| r.limited_by == Some(super::LevelLimit::MaxLevel))
                {
                    Some(ObjectCap::MaxLevel)
                } else {
                    None
                };
                ObjectPlan {
                    name: o.name.clone(),
                    status: Visibility::of_pixels(whole.pixels),
                    source: whole.source,
                    pixels: whole.pixels,
                    leaves: leaf_grid,
                    regions,
                    at_cap,
                }
            })
            .collect()
    }
}

/// Turns the prepass's footprints into a plan: per view its requirements, then their maximum.
/// `per_view` keeps each view's own plan too. `info.stages.reduce_ms` is filled in here.
pub fn build_plan(
    scene: &Scene,
    output: &PrepassOutput,
    mut info: PrepassInfo,
    per_view: bool,
) -> Plan {
    let start = std::time::Instant::now();
    let views: Vec<Requirements> = output
        .views
        .iter()
        .map(|view| Requirements::of_view(scene, view))
        .collect();
    let all = views
        .iter()
        .skip(1)
        .fold(views[0].clone(), |acc, v| acc.max(v));
    let textures = all.textures(scene);
    let objects = all.objects(scene, &textures, None);
    let partitions: Vec<Option<Partition>> = objects.iter().map(ObjectPlan::partition).collect();
    let views = per_view.then(|| {
        views
            .iter()
            .zip(&scene.camera_names)
            .map(|(v, camera)| {
                let textures = v.textures(scene);
                (v, camera, textures)
            })
            .map(|(v, camera, textures)| ViewPlan {
                camera: camera.clone(),
                textures: textures.iter().map(|t| [t.width, t.height]).collect(),
                objects: (v.objects(scene, &textures, Some(&partitions)).into_iter())
                    .map(|o| ViewObject {
                        source: o.source,
                        levels: o.regions.iter().map(|r| r.level).collect(),
                    })
                    .collect(),
            })
            .collect()
    });
    info.stages.reduce_ms = crate::prepass::gpu::elapsed_ms(start);
    info.millis = info.stages.total_ms();
    let totals = Totals {
        texture_bytes: textures.iter().map(|t| t.bytes).sum(),
        reference_texture_bytes: textures.iter().map(|t| t.reference_bytes).sum(),
    };
    Plan {
        scene: scene.path.display().to_string(),
        prepass: info,
        textures,
        objects,
        totals,
        views,
        budget: None,
        shards: None,
    }
}
