//! Charts, PNG and SVG (cost against error with its Pareto front; stability sweeps), drawn with plotters and the bundled DejaVu Sans
//! (ab_glyph: no system fonts, so a chart looks the same on every machine).

use anyhow::{anyhow, Context, Result};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;
use std::sync::Once;

const FONT: &str = "sans-serif";
const SIZE: (u32, u32) = (900, 600);

/// One named series of (error, cost) points.
pub struct Series<'a> {
    /// Its legend entry.
    pub name: &'a str,
    /// Its `(x, y)` points, in drawing order.
    pub points: Vec<(f64, f64)>,
}

/// A line chart of several series, written as PNG and SVG.
pub struct Chart<'a> {
    /// Its title.
    pub title: &'a str,
    /// Label of the x axis.
    pub x_label: &'a str,
    /// Label of the y axis.
    pub y_label: &'a str,
    /// The series, each in its own colour.
    pub series: Vec<Series<'a>>,
    /// How the x axis is scaled.
    pub x_scale: Scale,
    /// How the y axis is scaled.
    pub y_scale: Scale,
    /// Draw the Pareto front (cost-against-error charts, where lower is better in both).
    pub pareto: bool,
}

/// How an axis maps values.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scale {
    /// Values as they are.
    Linear,
    /// Base 10; values of zero or less cannot be placed and are left out.
    Log,
}

impl Scale {
    fn to_axis(self, v: f64) -> Option<f64> {
        match self {
            Scale::Linear => v.is_finite().then_some(v),
            Scale::Log => (v > 0.0 && v.is_finite()).then(|| v.log10()),
        }
    }

    fn value_at(self, v: f64) -> f64 {
        match self {
            Scale::Linear => v,
            Scale::Log => 10f64.powf(v),
        }
    }
}

fn register_font() -> Result<()> {
    static ONCE: Once = Once::new();
    let mut result = Ok(());
    ONCE.call_once(|| {
        let bytes = include_bytes!("../../assets/fonts/DejaVuSans.ttf");
        result = plotters::style::register_font(FONT, FontStyle::Normal, bytes)
            .map_err(|_| anyhow!("the bundled font does not load"));
    });
    result
}

/// The points no other point beats in both coordinates (lower is better in both), by x.
pub fn pareto_front(points: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let mut sorted: Vec<(f64, f64)> = points.to_vec();
    sorted.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    let mut front: Vec<(f64, f64)> = Vec::new();
    for p in sorted {
        if front.last().is_none_or(|last| p.1 < last.1) {
            front.push(p);
        }
    }
    front
}

impl Chart<'_> {
    /// Writes `<stem>.png` and `<stem>.svg` into `dir`.
    pub fn write(&self, dir: &Path, stem: &str) -> Result<()> {
        register_font()?;
        let mut rgb = vec![0u8; (SIZE.0 * SIZE.1 * 3) as usize];
        {
            let root = BitMapBackend::with_buffer(&mut rgb, SIZE).into_drawing_area();
            self.draw(&root)?;
            root.present().map_err(|e| anyhow!("{e}"))?;
        }
        let png = dir.join(format!("{stem}.png"));
        image::RgbImage::from_raw(SIZE.0, SIZE.1, rgb)
            .context("chart buffer")?
            .save(&png)
            .with_context(|| format!("cannot write {}", png.display()))?;
        let mut svg = String::new();
        {
            let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
            self.draw(&root)?;
            root.present().map_err(|e| anyhow!("{e}"))?;
        }
        let path = dir.join(format!("{stem}.svg"));
        std::fs::write(&path, svg).with_context(|| format!("cannot write {}", path.display()))
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        let fail = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("chart: {e:?}");
        root.fill(&WHITE).map_err(fail)?;
        // Points are placed in axis space (log10 of the value on a log axis), ticks show values.
        let place =
            |&(x, y): &(f64, f64)| Some((self.x_scale.to_axis(x)?, self.y_scale.to_axis(y)?));
        let all: Vec<(f64, f64)> = self
            .series
            .iter()
            .flat_map(|s| s.points.iter().filter_map(place))
            .collect();
        let range = |values: Vec<f64>| {
            let lo = values.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            if !lo.is_finite() {
                0.0..1.0
            } else {
                let pad = ((hi - lo) * 0.08).max(0.1);
                (lo - pad)..(hi + pad)
            }
        };
        let x_range = range(all.iter().map(|p| p.0).collect());
        let y_range = range(all.iter().map(|p| p.1).collect());
        let mut chart = ChartBuilder::on(root)
            .caption(self.title, (FONT, 24))
            .margin(16)
            .x_label_area_size(48)
            .y_label_area_size(72)
            .build_cartesian_2d(x_range, y_range)
            .map_err(fail)?;
        chart
            .configure_mesh()
            .x_labels(6)
            .y_labels(6)
            .x_label_formatter(&|v| format_tick(self.x_scale.value_at(*v)))
            .y_label_formatter(&|v| format_tick(self.y_scale.value_at(*v)))
            .x_desc(self.x_label)
            .y_desc(self.y_label)
            .label_style((FONT, 15))
            .axis_desc_style((FONT, 18))
            .draw()
            .map_err(fail)?;
        for (i, series) in self.series.iter().enumerate() {
            let colour = Palette99::pick(i).to_rgba();
            let mut line: Vec<(f64, f64)> = series.points.iter().filter_map(place).collect();
            line.sort_by(|a, b| a.0.total_cmp(&b.0));
            chart
                .draw_series(LineSeries::new(line.clone(), colour.stroke_width(2)))
                .map_err(fail)?
                .label(series.name)
                .legend(move |(x, y)| Circle::new((x + 10, y), 5, colour.filled()));
            chart
                .draw_series(line.iter().map(|&p| Circle::new(p, 5, colour.filled())))
                .map_err(fail)?;
        }
        if self.pareto {
            let front = pareto_front(&all);
            chart
                .draw_series(DashedLineSeries::new(
                    front.clone(),
                    6,
                    4,
                    BLACK.stroke_width(1),
                ))
                .map_err(fail)?
                .label("Pareto front")
                .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], BLACK));
            chart
                .draw_series(
                    front
                        .iter()
                        .map(|&p| Circle::new(p, 9, BLACK.stroke_width(1))),
                )
                .map_err(fail)?;
        }
        chart
            .configure_series_labels()
            .label_font((FONT, 16))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(fail)?;
        Ok(())
    }
}

/// Tick labels without trailing zeros: 0.5, 20, 1500; below 0.01, in scientific notation
/// (1e-4), so a log axis's small ticks never read as 0.
fn format_tick(v: f64) -> String {
    if v.abs() >= 10.0 {
        format!("{v:.0}")
    } else if v != 0.0 && v.abs() < 0.01 {
        format!("{v:.0e}")
    } else {
        format!("{v:.2}")
            .trim_end_matches('0')
            .trim_end_matches('.')
            .to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_drop_trailing_zeros_and_small_ones_never_read_as_zero() {
        let ticks: Vec<String> = [1500.0, 20.0, 0.5, 0.01, 0.001, 0.0001, 0.0]
            .map(format_tick)
            .into();
        assert_eq!(ticks, ["1500", "20", "0.5", "0.01", "1e-3", "1e-4", "0"]);
    }

    #[test]
    fn the_front_keeps_only_undominated_points() {
        let front = pareto_front(&[(1.0, 5.0), (2.0, 3.0), (2.5, 4.0), (0.5, 9.0), (3.0, 1.0)]);
        assert_eq!(front, vec![(0.5, 9.0), (1.0, 5.0), (2.0, 3.0), (3.0, 1.0)]);
    }
}
