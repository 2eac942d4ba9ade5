//! `lodplan bench`: prepass stage timings on both backends.

use anyhow::Result;
use std::path::Path;

pub(super) fn run_bench(_runs: usize, _json: Option<&Path>) -> Result<()> {
    anyhow::bail!("not yet")
}
