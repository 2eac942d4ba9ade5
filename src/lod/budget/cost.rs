//! What a plan's terrain geometry costs, region by region, at its planned level and at coarser
//! ones: what the budget steps with and what its baselines at the same memory are chosen with.
//!
//! With `mesher: regions` a region's bytes at a level are the refined grid's, a formula. With
//! the TIN or the RTIN they are counted on the plan's own mesh (built once), and a level off
//! divides them as it divides the refined grid's: a level multiplies the tolerance by the
//! scheme's edge shrink squared ([`crate::lod::RegionPlan::tolerance`]), and a TIN's triangles go
//! as one over its tolerance (the interpolation error goes as the edge squared), as a grid's go
//! as one over the edge squared.

use crate::lod::Plan;
use crate::mesh::geometry_bytes;
use crate::scene::{Geometry, Scene, TerrainMesher};
use crate::subdiv::Scheme;
use crate::terrain::{estimate_geometry_bytes, Terrain};
use anyhow::Result;

/// Per terrain object, per region, the geometry bytes of the plan's mesh: what a level off
/// saves.
#[derive(Debug, Clone)]
pub struct GeometryCosts {
    scheme: Scheme,
    /// Per object (`None` for meshes), per region: (planned level, bytes at it).
    objects: Vec<Option<Vec<(u32, u64)>>>,
}

impl GeometryCosts {
    /// The costs of `plan`'s terrains (an RTIN plan's built once to count them).
    pub fn of(scene: &Scene, plan: &Plan) -> Result<Self> {
        let scheme = plan.prepass.subdivision.scheme;
        let objects = (scene.objects.iter().enumerate())
            .map(|(o, object)| {
                let Geometry::Terrain(terrain) = &object.geometry else {
                    return Ok(None);
                };
                let regions = &plan.objects[o].regions;
                let bytes = match plan.prepass.subdivision.mesher {
                    TerrainMesher::Regions => (regions.iter())
                        .map(|r| estimate_geometry_bytes(terrain, &[r.level], scheme))
                        .collect(),
                    _ if plan.prepass.subdivision.tin_tolerance.is_some() => anyhow::bail!(
                        "a memory budget trades regions' levels, and tin_tolerance holds terrain {:?} to one tolerance everywhere: budget without it",
                        object.name
                    ),
                    TerrainMesher::TexelGrid => anyhow::bail!(
                        "a memory budget trades regions' levels, and mesher texel_grid meshes terrain {:?} whatever its levels: budget with another mesher",
                        object.name
                    ),
                    TerrainMesher::Rtin | TerrainMesher::Tin => {
                        counted_region_bytes(plan, o, terrain)?
                    }
                };
                Ok(Some(regions.iter().map(|r| r.level).zip(bytes).collect()))
            })
            .collect::<Result<_>>()?;
        Ok(Self { scheme, objects })
    }

    /// Region `region` of terrain `object` at `level` (at most its planned level).
    pub fn region_bytes(&self, scene: &Scene, object: usize, region: usize, level: u32) -> u64 {
        let Geometry::Terrain(terrain) = &scene.objects[object].geometry else {
            return 0;
        };
        let (planned, bytes) = self.objects[object].as_ref().expect("a terrain")[region];
        if level == planned {
            return bytes;
        }
        let grid = |level: u32| estimate_geometry_bytes(terrain, &[level], self.scheme);
        let ratio = grid(level) as f64 / grid(planned).max(1) as f64;
        (bytes as f64 * ratio).round() as u64
    }

    /// Every terrain with its regions at `levels_of(object)` (`None`: as planned).
    pub fn total(&self, scene: &Scene, levels_of: impl Fn(usize) -> Option<Vec<u32>>) -> u64 {
        (self.objects.iter().enumerate())
            .filter_map(|(o, regions)| Some((o, regions.as_ref()?)))
            .map(|(o, regions)| {
                let levels = levels_of(o)
                    .unwrap_or_else(|| regions.iter().map(|&(level, _)| level).collect());
                (levels.iter().enumerate())
                    .map(|(r, &level)| self.region_bytes(scene, o, r, level))
                    .sum::<u64>()
            })
            .sum()
    }
}

/// Per region, the bytes of its part of the plan's RTIN or TIN (its triangles and the vertices
/// they use, as the bake's manifest counts them).
fn counted_region_bytes(plan: &Plan, object: usize, terrain: &Terrain) -> Result<Vec<u64>> {
    let partition = (plan.objects[object].partition()).expect("a terrain's plan has leaves");
    let mesh = plan.meshing(object, terrain).build(terrain, &partition)?;
    let all: Vec<u32> = (0..partition.regions.len() as u32).collect();
    Ok((mesh.region_counts(&all).into_iter())
        .map(|(vertices, triangles)| geometry_bytes(vertices, triangles))
        .collect())
}
