//! The planned terrain mesh: every region subdivided to its own level, stitched crack-free,
//! displaced by the height map.
//!
//! Each region's base grid is refined with sqrt(3) in the flat (u, v) domain, independently and
//! in parallel. sqrt(3) trisects boundary edges every second step, so after `L` steps a region
//! border has `3^floor(L/2)` segments per base edge: the finer side's border vertices always
//! include the coarser side's. Stitching then only has to split each coarse border triangle into
//! a fan from its inner vertex through the finer neighbour's extra border vertices. Border
//! vertices are welded by an exact integer key (their position in units of the finest border
//! segment), their (u, v) is recomputed from that key, and every vertex goes through the same
//! `Terrain::position`, so shared vertices are one vertex: no cracks, no T-junctions. Normals
//! are the height field's ([`Terrain::normal`]), so they too agree across borders.

use super::{Partition, Terrain};
use crate::mesh::EdgeTable;
use crate::mesh::TriMesh;
use crate::subdiv::{subdivide, Base, Scheme, Smoothing};
use anyhow::{bail, Result};
use glam::{DVec3, Vec2, Vec3};
use rayon::prelude::*;
use std::collections::{BTreeSet, HashMap};

/// A displaced terrain mesh with normals and the region of every triangle.
#[derive(Debug, Clone)]
pub struct TerrainMesh {
    pub mesh: TriMesh,
    pub normals: Vec<Vec3>,
    pub triangle_region: Vec<u32>,
}

/// Triangles the terrain will have at `levels` (one per region), before stitching adds its fans:
/// for refusing oversized requests before allocating anything.
pub fn estimate_triangles(terrain: &Terrain, levels: &[u32], scheme: Scheme) -> u64 {
    let per_region = 2 * terrain.cells_per_region[0] as u64 * terrain.cells_per_region[1] as u64;
    levels
        .iter()
        .map(|&l| per_region.saturating_mul(scheme.triangles_per_base_triangle(l)))
        .fold(0u64, u64::saturating_add)
}

/// One region after subdivision, in the flat domain.
struct RegionMesh {
    uv: Vec<DVec3>,
    triangles: Vec<[u32; 3]>,
    /// Boundary edges `[a, b]`, directed as their triangle runs.
    border: Vec<[u32; 2]>,
}

/// Builds the terrain cut by `partition`, at one level per region (`levels[r]` for
/// `partition.regions[r]`) of `scheme`.
pub fn build_terrain_mesh(
    terrain: &Terrain,
    partition: &Partition,
    levels: &[u32],
    scheme: Scheme,
) -> Result<TerrainMesh> {
    if scheme == Scheme::Sqrt3Openmesh {
        // Seen on a flat unit square: after two steps no boundary vertex is left on y = 0.
        bail!(
            "scheme sqrt3-openmesh cannot build terrains: OpenMesh's Sqrt3T relaxes boundary \
             vertices, so region borders leave their lines and cannot be stitched; use sqrt3 \
             (the same scheme, native) for terrains and sqrt3-openmesh for `lodplan subdivide`"
        );
    }
    let border_segments = |level: u32| scheme.border_segments(level);
    assert_eq!(
        levels.len(),
        partition.regions.len(),
        "one level per region"
    );
    let regions: Vec<RegionMesh> = (partition.regions.par_iter().zip(levels))
        .map(|(rect, &level)| {
            let (p, t, corners) = terrain.base_region(partition, rect);
            let base = Base {
                positions: &p,
                triangles: &t,
                sharp_corners: &corners,
            };
            let (uv, triangles) = subdivide(scheme, &base, level, Smoothing::Flat)?;
            let edges = EdgeTable::new(&triangles)?;
            let border = (0..edges.ends.len())
                .filter(|&e| edges.is_boundary(e as u32))
                .map(|e| edges.ends[e])
                .collect();
            Ok(RegionMesh {
                uv,
                triangles,
                border,
            })
        })
        .collect::<Result<_>>()?;

    let finest = border_segments(levels.iter().copied().max().unwrap_or(0));
    // The lattice every border vertex of every region lies on: a region of `w` leaves has
    // cells of `w / C` leaves and border points at `j / segments` of a cell, and `segments`
    // divides `finest` (both are powers of the same base), so `C * finest` units per leaf
    // hold them all exactly.
    let [ux, uz] = [0, 1]
        .map(|a| (partition.leaves[a] as i64) * (terrain.cells_per_region[a] as i64) * finest);
    let key_of = |p: DVec3| {
        (
            (p.x * ux as f64).round() as i64,
            (p.y * uz as f64).round() as i64,
        )
    };
    let uv_of_key = |(kx, kz): (i64, i64)| {
        Vec2::new(
            (kx as f64 / ux as f64) as f32,
            (kz as f64 / uz as f64) as f32,
        )
    };

    let mut uvs: Vec<Vec2> = Vec::new();
    let mut welded: HashMap<(i64, i64), u32> = HashMap::new();
    let mut triangles = Vec::new();
    let mut triangle_region = Vec::new();
    // Pass 1, weld: border vertices by key, interior vertices are their region's alone. All
    // regions first, so that a region can find its neighbours' border vertices.
    let globals: Vec<Vec<u32>> = regions
        .iter()
        .map(|region| {
            let mut on_border = vec![false; region.uv.len()];
            for &[a, b] in &region.border {
                on_border[a as usize] = true;
                on_border[b as usize] = true;
            }
            region
                .uv
                .iter()
                .zip(&on_border)
                .map(|(&p, &border)| {
                    let mut push = |uv: Vec2| {
                        uvs.push(uv);
                        uvs.len() as u32 - 1
                    };
                    if border {
                        let key = key_of(p);
                        *welded.entry(key).or_insert_with(|| push(uv_of_key(key)))
                    } else {
                        push(Vec2::new(p.x as f32, p.y as f32))
                    }
                })
                .collect()
        })
        .collect();
    let lines = BorderLines::new(welded.keys().copied());
    // Pass 2, stitch and emit.
    for (r, region) in regions.iter().enumerate() {
        let global = &globals[r];
        // Per border segment of this region, the keys of its points: its start, then every
        // other region's border vertex on it (a finer neighbour's, a smaller neighbour's
        // corner), in order.
        let segment_points: HashMap<[u32; 2], Vec<(i64, i64)>> = region
            .border
            .iter()
            .map(|&[a, b]| {
                let (ka, kb) = (key_of(region.uv[a as usize]), key_of(region.uv[b as usize]));
                ([a, b], lines.points_from(ka, kb))
            })
            .collect();
        for tri in &region.triangles {
            // The triangle's outline, corner by corner, with inserted border points.
            let mut outline = Vec::with_capacity(3);
            let mut split_sides = Vec::new();
            for k in 0..3 {
                let (a, b) = (tri[k], tri[(k + 1) % 3]);
                match segment_points.get(&[a, b]) {
                    Some(points) if points.len() > 1 => {
                        split_sides.push(k);
                        outline.extend(points.iter().map(|key| welded[key]));
                    }
                    _ => outline.push(global[a as usize]),
                }
            }
            let mut emit = |t: [u32; 3]| {
                triangles.push(t);
                triangle_region.push(r as u32);
            };
            match split_sides.as_slice() {
                [] => emit(tri.map(|v| global[v as usize])),
                // Points on one side: a fan from the opposite corner over the outline's pieces
                // (the two sides at the apex are the fan's own edges).
                [k] => {
                    let apex = global[tri[(k + 2) % 3] as usize];
                    let n = outline.len();
                    for i in 0..n {
                        let (a, b) = (outline[i], outline[(i + 1) % n]);
                        if a != apex && b != apex {
                            emit([a, b, apex]);
                        }
                    }
                }
                // Points on several sides (a one-triangle-wide region corner): a fan from the
                // centroid, which sees every outline point.
                _ => {
                    let centre = tri.iter().map(|&v| region.uv[v as usize]).sum::<DVec3>() / 3.0;
                    uvs.push(Vec2::new(centre.x as f32, centre.y as f32));
                    let c = uvs.len() as u32 - 1;
                    let n = outline.len();
                    for i in 0..n {
                        emit([outline[i], outline[(i + 1) % n], c]);
                    }
                }
            }
        }
    }

    let positions: Vec<Vec3> = uvs.par_iter().map(|&uv| terrain.position(uv)).collect();
    // The continuous surface's normals, not the facets': a coarse region is shaded like a fine
    // one wherever its positions agree with the surface.
    let normals: Vec<Vec3> = uvs.par_iter().map(|&uv| terrain.normal(uv)).collect();
    Ok(TerrainMesh {
        mesh: TriMesh {
            positions,
            uvs: Some(uvs),
            triangles,
        },
        normals,
        triangle_region,
    })
}

/// Every welded border vertex, by the grid line it lies on: for finding the points that other
/// regions put on a border segment.
struct BorderLines {
    /// Per `kz`, the `kx` of the vertices on that line of constant v.
    along_u: HashMap<i64, BTreeSet<i64>>,
    /// Per `kx`, the `kz` of the vertices on that line of constant u.
    along_v: HashMap<i64, BTreeSet<i64>>,
}

impl BorderLines {
    fn new(keys: impl Iterator<Item = (i64, i64)>) -> Self {
        let mut lines = Self {
            along_u: HashMap::new(),
            along_v: HashMap::new(),
        };
        for (kx, kz) in keys {
            lines.along_u.entry(kz).or_default().insert(kx);
            lines.along_v.entry(kx).or_default().insert(kz);
        }
        lines
    }

    /// The points of the segment from `a` to `b` (on a line of constant u or v): `a`, then every
    /// border vertex strictly between them, in order from `a`; `b` is the next segment's.
    fn points_from(&self, a: (i64, i64), b: (i64, i64)) -> Vec<(i64, i64)> {
        // `along_u` keys a line by its kz and holds kx; `along_v` the other way round.
        let along_u = a.1 == b.1;
        debug_assert!(along_u || a.0 == b.0, "region borders run along u or v");
        let (line, at, from, to) = if along_u {
            (&self.along_u, a.1, a.0, b.0)
        } else {
            (&self.along_v, a.0, a.1, b.1)
        };
        let point = |along: i64| if along_u { (along, at) } else { (at, along) };
        let mut points = vec![a];
        if let Some(set) = line.get(&at) {
            let inner = set.range(from.min(to) + 1..from.max(to));
            if from < to {
                points.extend(inner.map(|&k| point(k)));
            } else {
                points.extend(inner.rev().map(|&k| point(k)));
            }
        }
        points
    }
}
