//! Upsamples a 16-bit grayscale height map by an integer factor with a bicubic (Catmull-Rom)
//! filter: the large DEMs of the scale-out measurement (README "Large terrains: tiles, shards
//! and Slurm") are made from the real ETOPO5 globe this way.
//! `cargo run --release --example upsample_heightmap -- IN.png OUT.png FACTOR`

use anyhow::{bail, Context, Result};
use image::imageops::FilterType;

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [input, output, factor] = args.as_slice() else {
        bail!("usage: upsample_heightmap IN.png OUT.png FACTOR");
    };
    let factor: u32 = factor.parse().context("FACTOR is a whole number")?;
    let image = image::open(input).with_context(|| format!("cannot read {input}"))?;
    let gray = image.to_luma16();
    let (w, h) = gray.dimensions();
    let big = image::imageops::resize(&gray, w * factor, h * factor, FilterType::CatmullRom);
    big.save(output)
        .with_context(|| format!("cannot write {output}"))?;
    println!("{input} {w}x{h} -> {output} {}x{}", w * factor, h * factor);
    Ok(())
}
