//! `report.html`, the page `compare` writes for people: the table, the charts, and the images of
//! the reference, the finest plan and uniform subdivision at about the plan's memory, side by
//! side, each plan and uniform image with its FLIP error map behind a toggle, so a user sees where
//! each one's error is. Self-contained: every image and chart is in the page as a data URI, so
//! the file can be mailed or opened from anywhere.

use super::megabytes;
use crate::eval::compare::{Comparison, Point, SeriesKind};
use anyhow::{Context, Result};
use base64::Engine;
use std::fmt::Write as _;
use std::path::Path;

/// The page for `c`, whose images and charts lie in `dir` (`images/<label>.png`,
/// `images/<label>.diff.png`, `<chart>.svg`), as `compare` writes them.
pub fn report_html(c: &Comparison, dir: &Path) -> Result<String> {
    let mut s = String::new();
    let _ = write!(
        s,
        "<!doctype html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\
         <title>lodplan compare: {scene}</title><style>{STYLE}</style></head>\n<body>\n\
         <h1>lodplan compare</h1>\n<p>{scene}: reference {terrain}, rendered at \
         {w} x {h} by the {referee} referee.</p>\n",
        scene = escape(&c.scene),
        terrain = escape(&c.reference.terrain()),
        w = c.reference.render[0],
        h = c.reference.render[1],
        referee = c.reference.referee.name(),
    );
    if let Some((plan, uniform)) = side_by_side(c) {
        s.push_str("<h2>Where the error is</h2>\n<p>The finest plan and uniform subdivision at about its memory, beside the reference. <button id=\"toggle\" type=\"button\">show the error maps (FLIP)</button></p>\n<div class=\"row\" id=\"images\">\n");
        figure(&mut s, dir, "reference", "the reference", false)?;
        for p in [plan, uniform] {
            let caption = format!(
                "{} {}: {:.2} MB, MSE {:.2}",
                p.series.name(),
                p.setting(),
                megabytes(p.memory_bytes()),
                p.mse
            );
            figure(&mut s, dir, &p.label, &caption, true)?;
        }
        s.push_str("</div>\n");
    }
    s.push_str("<h2>Cost against error</h2>\n<div class=\"row\">\n");
    for chart in ["memory_vs_error", "geometry_vs_error", "time_vs_error"] {
        let path = dir.join(format!("{chart}.svg"));
        if path.is_file() {
            let _ = writeln!(
                s,
                "<img class=\"chart\" alt=\"{chart}\" src=\"{}\">",
                data_uri(&path, "image/svg+xml")?
            );
        }
    }
    s.push_str("</div>\n<h2>Every point</h2>\n");
    table(&mut s, c);
    s.push_str(SCRIPT);
    s.push_str("</body></html>\n");
    Ok(s)
}

/// The finest planned-error point and the uniform level below the reference whose memory is
/// nearest to it (by ratio).
fn side_by_side(c: &Comparison) -> Option<(&Point, &Point)> {
    let plan = (c.points.iter())
        .filter(|p| p.series == SeriesKind::PlannedError && p.pixel_error.is_some())
        .min_by(|a, b| {
            a.pixel_error
                .partial_cmp(&b.pixel_error)
                .expect("finite targets")
        })?;
    let distance = |p: &Point| {
        (p.memory_bytes().max(1) as f64 / plan.memory_bytes().max(1) as f64)
            .ln()
            .abs()
    };
    let uniform = (c.points.iter())
        .filter(|p| p.is_measured_uniform())
        .min_by(|a, b| distance(a).total_cmp(&distance(b)))?;
    Some((plan, uniform))
}

/// A figure of `images/<label>.png`, with its error map behind the toggle when `with_diff`.
fn figure(s: &mut String, dir: &Path, label: &str, caption: &str, with_diff: bool) -> Result<()> {
    let image = data_uri(&dir.join(format!("images/{label}.png")), "image/png")?;
    let _ = write!(
        s,
        "<figure><img class=\"render\" alt=\"{label}\" src=\"{image}\">"
    );
    if with_diff {
        let diff = data_uri(&dir.join(format!("images/{label}.diff.png")), "image/png")?;
        let _ = write!(
            s,
            "<img class=\"diff\" alt=\"{label} error map\" src=\"{diff}\">"
        );
    }
    let _ = writeln!(s, "<figcaption>{}</figcaption></figure>", escape(caption));
    Ok(())
}

/// Every point as a table row.
fn table(s: &mut String, c: &Comparison) {
    let mse = match c.reference.seeds {
        Some(n) => format!("MSE, converged from {n} seeds"),
        None => "MSE".to_string(),
    };
    let _ = writeln!(
        s,
        "<table><tr><th>series</th><th>setting</th><th>triangles</th><th>geometry MB</th><th>texture MB</th><th>{mse}</th><th>FLIP</th><th>Hausdorff</th></tr>"
    );
    for p in &c.points {
        let _ = writeln!(
            s,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{:.3}</td><td>{:.3}</td><td>{:.3}</td><td>{:.4}</td><td>{:.4}</td></tr>",
            p.series.name(),
            escape(&p.setting()),
            p.triangles,
            megabytes(p.geometry_bytes),
            megabytes(p.texture_bytes),
            p.mse,
            p.flip,
            p.hausdorff
        );
    }
    s.push_str("</table>\n");
}

/// The file at `path` as a `data:` URI.
fn data_uri(path: &Path, mime: &str) -> Result<String> {
    let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
    let encoded = base64::engine::general_purpose::STANDARD.encode(bytes);
    Ok(format!("data:{mime};base64,{encoded}"))
}

/// `text` safe inside HTML.
fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

const STYLE: &str = "body{font-family:sans-serif;margin:2em;max-width:110em}\
.row{display:flex;flex-wrap:wrap;gap:1em}figure{margin:0}\
img.render,img.diff{max-width:36em;width:100%}img.chart{max-width:36em}\
#images img.diff{display:none}#images.diffs img.diff{display:block}#images.diffs img.render{display:none}\
#images.diffs figure:first-child img.render{display:block}\
table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:.2em .5em;text-align:right}";

/// The toggle, and what a test reads after the page loaded: how many images it has and how
/// many decoded (`data-images`, `data-loaded` on the body).
const SCRIPT: &str = "<script>\
const box=document.getElementById('images'),button=document.getElementById('toggle');\
if(button){button.onclick=()=>{box.classList.toggle('diffs');\
button.textContent=box.classList.contains('diffs')?'show the images':'show the error maps (FLIP)';};}\
window.addEventListener('load',()=>{const all=[...document.images];\
document.body.dataset.images=all.length;\
document.body.dataset.loaded=all.filter(i=>i.complete&&i.naturalWidth>0).length;});\
</script>\n";
