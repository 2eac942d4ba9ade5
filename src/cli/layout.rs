//! How a bake cuts and writes its terrains: options shared by `bake` and `plan --shards`.

use crate::lod::{BakeLayout, UniformReference};

/// How a bake cuts and writes its terrains: shared by `bake` and `plan --shards`.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct LayoutOptions {
    /// Bake each terrain in square tiles of this many leaves, one OBJ/PLY/glTF buffer each, so
    /// that memory follows the tile, not the terrain (default: one file set per terrain).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..))]
    pub tile_leaves: Option<u32>,
    /// Level of the uniform reference bake (default: the largest planned level).
    #[arg(long)]
    pub uniform: Option<u32>,
    /// Write no uniform reference (it can be many times the plan's size).
    #[arg(long, conflicts_with = "uniform")]
    pub no_uniform: bool,
}

impl LayoutOptions {
    /// The layout these options ask for.
    pub fn layout(&self) -> BakeLayout {
        BakeLayout {
            tile_leaves: self.tile_leaves,
            uniform: match (self.no_uniform, self.uniform) {
                (true, _) => UniformReference::Skip,
                (false, Some(level)) => UniformReference::Level(level),
                (false, None) => UniformReference::Finest,
            },
        }
    }

    /// Whether any of them was given.
    pub(super) fn given(&self) -> bool {
        self.tile_leaves.is_some() || self.uniform.is_some() || self.no_uniform
    }
}
