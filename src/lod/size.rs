//! The size policy: a texture's continuous requirement into its planned size and bytes.

use super::plan::{TextureLimit, TexturePlan, Visibility};
use super::texture::Requirement;
use crate::prepass::Source;
use crate::scene::{PlanSettings, TextureSource, UnseenPolicy};

/// A texture's plan from its requirement (`None`: no pixel shows it): the target's texels per
/// pixel, bias, rounding, the `[min_size, max_size]` clamp, never past its reference (an
/// image's own size, a procedural texture's reference size: nothing finer exists to judge it
/// by, and a render cannot tell it apart), the unseen policy.
pub(super) fn plan_texture(
    texture: &crate::scene::Texture,
    requirement: Option<Requirement>,
    settings: &PlanSettings,
) -> TexturePlan {
    let (kind, reference, cap) = match &texture.source {
        TextureSource::Image { width, height, .. } => {
            ("image", [*width, *height], TextureLimit::Source)
        }
        TextureSource::Procedural { .. } => {
            let r = settings.procedural_reference_size;
            ("procedural", [r, r], TextureLimit::Reference)
        }
        TextureSource::TerrainNormal { width, height, .. } => {
            ("terrain-normal", [*width, *height], TextureLimit::Source)
        }
    };
    let bias = settings.bias(texture.usage);
    let mut limited_by = None;
    let size = match requirement {
        None => match settings.unseen {
            UnseenPolicy::Min => [settings.min_size; 2],
            UnseenPolicy::Reference => reference,
        },
        Some(req) => {
            let factor = 2f64.powi(bias) * settings.texels_per_pixel();
            [req.width, req.height].map(|r| {
                let (size, hit_max) = round_and_clamp(r * factor, settings);
                if hit_max {
                    limited_by = Some(TextureLimit::MaxSize);
                }
                size
            })
        }
    };
    // Past the reference, the reference binds, whatever else clamped the size on the way.
    if size[0] > reference[0] || size[1] > reference[1] {
        limited_by = Some(cap);
    }
    let size = if settings.mip_chain() && requirement.is_some() {
        let on_chain = on_mip_chain(size, reference);
        let fitted = within_max_size(on_chain, settings.max_size);
        if fitted != on_chain {
            limited_by = Some(TextureLimit::MaxSize);
        }
        fitted
    } else {
        size
    };
    let size = [size[0].min(reference[0]), size[1].min(reference[1])];
    TexturePlan {
        name: texture.name.clone(),
        usage: texture.usage,
        kind: kind.to_string(),
        reference,
        width: size[0],
        height: size[1],
        status: Visibility::of_pixels(requirement.map_or(0, |r| r.pixels)),
        source: requirement.map_or(Source::Unseen, |r| r.source),
        required: requirement
            .map(|r| [r.width, r.height])
            .filter(|r| r.iter().all(|v| v.is_finite())),
        bias,
        limited_by,
        pixels: requirement.map_or(0, |r| r.pixels),
        bytes: texture.usage.bytes_at(size),
        reference_bytes: texture.usage.bytes_at(reference),
    }
}

/// The smallest level of `reference`'s mip chain (each axis halved, rounding down, as a chain
/// is built) at least `size` on both axes; the reference itself when `size` exceeds it.
fn on_mip_chain(size: [u32; 2], reference: [u32; 2]) -> [u32; 2] {
    let mut level = reference;
    loop {
        let next = level.map(|r| (r / 2).max(1));
        if next == level || next[0] < size[0] || next[1] < size[1] {
            return level;
        }
        level = next;
    }
}

/// `size`, a level of a mip chain, halved down the chain (as [`on_mip_chain`] halves) until no
/// side passes `max_size`: a reference larger than `max_size` (a 17280 x 8640 terrain's normal
/// map under the default 16384) rounds up onto its chain past the clamp.
fn within_max_size(mut size: [u32; 2], max_size: u32) -> [u32; 2] {
    while size.iter().any(|&s| s > max_size.max(1)) {
        size = size.map(|s| (s / 2).max(1));
    }
    size
}

/// Relative slack below which a requirement counts as the integer under it: f32 derivatives
/// carry about 1e-7 of noise, which must not turn an exact 256 into 257.
const ROUNDING_SLACK: f64 = 1e-5;

/// Rounds a continuous size up (optionally to a power of two) and clamps it to
/// `[min_size, max_size]`; says whether `max_size` bound it. NaN counts as infinite.
fn round_and_clamp(size: f64, settings: &PlanSettings) -> (u32, bool) {
    let max = settings.max_size as f64;
    if size.is_nan() || size * (1.0 - ROUNDING_SLACK) > max {
        return (settings.max_size, true);
    }
    let mut rounded = (size * (1.0 - ROUNDING_SLACK)).ceil().max(1.0) as u32;
    if settings.power_of_two {
        rounded = rounded.next_power_of_two();
    }
    let hit_max = rounded > settings.max_size;
    (rounded.clamp(settings.min_size, settings.max_size), hit_max)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_go_up_onto_the_references_chain_both_axes_alike() {
        assert_eq!(on_mip_chain([355, 276], [2048, 2048]), [512, 512]);
        assert_eq!(on_mip_chain([512, 100], [2048, 2048]), [512, 512]);
        assert_eq!(on_mip_chain([513, 100], [2048, 2048]), [1024, 1024]);
        // Odd references halve as their mip chains do (rounding down).
        assert_eq!(on_mip_chain([100, 40], [1000, 600]), [125, 75]);
        assert_eq!(on_mip_chain([1, 1], [4, 2]), [1, 1]);
        assert_eq!(on_mip_chain([5000, 10], [4096, 4096]), [4096, 4096]);
    }

    /// A terrain normal map capped at `cap`, of a height map of `samples`.
    fn terrain_map(cap: [u32; 2], samples: [u32; 2]) -> crate::scene::Texture {
        crate::scene::Texture {
            name: "terrain.normal".into(),
            usage: crate::scene::TextureUsage::Normal,
            source: TextureSource::TerrainNormal {
                object: 0,
                width: cap[0],
                height: cap[1],
                samples,
            },
        }
    }

    /// A requirement of `size` texels, seen directly.
    fn seen(size: [f64; 2]) -> Requirement {
        Requirement {
            width: size[0],
            height: size[1],
            pixels: 1,
            source: Source::Direct,
        }
    }

    #[test]
    fn a_chain_past_max_size_steps_down_to_the_level_within_it() {
        assert_eq!(within_max_size([17280, 8640], 16384), [8640, 4320]);
        assert_eq!(within_max_size([16384, 100], 16384), [16384, 100]);
        // The planned size of a seen texture whose reference passes max_size: the 4x globe's
        // mesh-frame map.
        let texture = terrain_map([17280, 8640], [4320, 2160]);
        let requirement = seen([16000.0, 8000.0]);
        let plan = plan_texture(&texture, Some(requirement), &PlanSettings::default());
        assert_eq!([plan.width, plan.height], [8640, 4320]);
        assert_eq!(plan.limited_by, Some(TextureLimit::MaxSize));
    }

    #[test]
    fn a_requirement_past_max_size_and_the_reference_is_limited_by_the_reference() {
        // The demo's terrain map in the flat frame: its view asks thousands of texels,
        // max_size clamps that to 4096, and the height map's 120 x 91 samples bind, with or
        // without a mip chain.
        let texture = terrain_map([120, 91], [120, 91]);
        let requirement = seen([2990.0, 1385.0]);
        for mip_chain in [true, false] {
            let settings = PlanSettings {
                max_size: 4096,
                mip_chain: Some(mip_chain),
                ..PlanSettings::default()
            };
            let plan = plan_texture(&texture, Some(requirement), &settings);
            assert_eq!([plan.width, plan.height], [120, 91]);
            assert_eq!(plan.limited_by, Some(TextureLimit::Source), "{mip_chain}");
        }
    }

    #[test]
    fn rounding_ignores_float_noise_but_rounds_real_excess_up() {
        let s = PlanSettings::default();
        assert_eq!(round_and_clamp(256.0, &s), (256, false));
        assert_eq!(round_and_clamp(256.0 * (1.0 + 1e-7), &s), (256, false));
        assert_eq!(round_and_clamp(256.01, &s), (257, false));
        assert_eq!(round_and_clamp(0.2, &s), (1, false));
        assert_eq!(round_and_clamp(f64::INFINITY, &s), (16384, true));
        assert_eq!(round_and_clamp(f64::NAN, &s), (16384, true));
        let pow2 = PlanSettings {
            power_of_two: true,
            max_size: 1000,
            ..PlanSettings::default()
        };
        assert_eq!(round_and_clamp(300.0, &pow2), (512, false));
        assert_eq!(round_and_clamp(600.0, &pow2), (1000, true));
    }
}
