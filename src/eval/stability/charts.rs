//! The sweeps' charts.

use super::StabilityReport;
use crate::eval::chart::{Chart, Scale, Series};
use anyhow::Result;
use std::path::Path;

/// The sweeps' charts, PNG and SVG, into `dir`.
pub fn write_charts(report: &StabilityReport, dir: &Path) -> Result<()> {
    let indexed = |values: Vec<f64>| -> Vec<(f64, f64)> {
        values
            .into_iter()
            .enumerate()
            .map(|(i, v)| (i as f64 + 1.0, v))
            .collect()
    };
    let cases = &report.perturbation.cases;
    Chart {
        title: "Plan change under 0.1 % moves and 0.1 degree turns",
        x_label: "perturbation (per camera: +x -x +y -y +z -z, yaw +-, pitch +-)",
        y_label: "largest change",
        series: vec![
            Series {
                name: "region levels",
                points: indexed(cases.iter().map(|c| c.distance.levels).collect()),
            },
            Series {
                name: "texture size (powers of two)",
                points: indexed(cases.iter().map(|c| c.distance.octaves).collect()),
            },
        ],
        x_scale: Scale::Linear,
        y_scale: Scale::Linear,
        pareto: false,
    }
    .write(dir, "perturbation")?;
    let g = &report.grazing.points;
    let required = |k: usize| {
        g.iter()
            .filter_map(|p| Some((p.angle_deg as f64, p.required?[k])))
            .collect()
    };
    Chart {
        title: "A textured plane from facing to edge-on",
        x_label: "tilt from facing (degrees)",
        y_label: "required texels (log)",
        series: vec![
            Series {
                name: "width (along the tilt axis)",
                points: required(0),
            },
            Series {
                name: "height (foreshortened)",
                points: required(1),
            },
        ],
        x_scale: Scale::Linear,
        y_scale: Scale::Log,
        pareto: false,
    }
    .write(dir, "grazing_texture")?;
    Chart {
        title: "A flat terrain region from above to grazing",
        x_label: "tilt from straight down (degrees)",
        y_label: "subdivision level",
        series: vec![Series {
            name: "level",
            points: g
                .iter()
                .map(|p| (p.angle_deg as f64, p.level as f64))
                .collect(),
        }],
        x_scale: Scale::Linear,
        y_scale: Scale::Linear,
        pareto: false,
    }
    .write(dir, "grazing_terrain")?;
    let r = &report.raster.points;
    Chart {
        title: "Convergence with the raster size",
        x_label: "raster long side (pixels, log)",
        y_label: "distance to the largest raster's plan",
        series: vec![
            Series {
                name: "region levels",
                points: r
                    .iter()
                    .map(|p| (p.long_side as f64, p.distance.levels))
                    .collect(),
            },
            Series {
                name: "texture size (powers of two)",
                points: r
                    .iter()
                    .map(|p| (p.long_side as f64, p.distance.octaves))
                    .collect(),
            },
        ],
        x_scale: Scale::Log,
        y_scale: Scale::Linear,
        pareto: false,
    }
    .write(dir, "raster_convergence")?;
    Chart {
        title: "Prepass time against the raster size",
        x_label: "raster long side (pixels, log)",
        y_label: "prepass (ms, log)",
        series: vec![Series {
            name: "prepass",
            points: r
                .iter()
                .map(|p| (p.long_side as f64, p.prepass_ms))
                .collect(),
        }],
        x_scale: Scale::Log,
        y_scale: Scale::Log,
        pareto: false,
    }
    .write(dir, "raster_time")?;
    let a = &report.animation;
    let frames = a.frames.len();
    Chart {
        title: "Terrain triangles frame by frame, and the union plan",
        x_label: "frame",
        y_label: "terrain triangles",
        series: vec![
            Series {
                name: "frame",
                points: indexed(
                    a.frames
                        .iter()
                        .map(|f| f.terrain_triangles as f64)
                        .collect(),
                ),
            },
            Series {
                name: "union",
                points: indexed(vec![a.union_terrain_triangles as f64; frames]),
            },
        ],
        x_scale: Scale::Linear,
        y_scale: Scale::Linear,
        pareto: false,
    }
    .write(dir, "animation")?;
    Ok(())
}
