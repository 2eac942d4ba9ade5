use clap::Parser;

use lodplan::cli::{Cli, Command};

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    if matches!(cli.command, Command::Compare { .. } | Command::Demo { .. }) {
        return_freed_memory();
    }
    match lodplan::cli::run(cli) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("lodplan: error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}

/// Large blocks freed go back to the system at once, for the sweeps only. glibc raises its mmap
/// threshold to the size of each large block freed (up to 32 MB), and blocks below it then come
/// from heaps that keep what is freed: `compare` builds and drops meshes, BVHs and FLIP's images
/// of tens of MB point after point, and `lodplan demo`'s peak resident fell from 475 to 410 MB
/// with the threshold held at glibc's default of 128 KB, in the same time. Not for the other
/// commands: every large block is then fresh pages from the kernel, and a bake that makes tile
/// after tile, or `bench terrain`'s lattice run after run, pays a page fault per 4 KB of output
/// (the lattice at level 6 took 36 ms where it took 12 with the heap's pages reused).
#[cfg(all(target_os = "linux", target_env = "gnu"))]
fn return_freed_memory() {
    // SAFETY: sets an allocator parameter, before any other thread exists.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 128 * 1024);
    }
}

#[cfg(not(all(target_os = "linux", target_env = "gnu")))]
fn return_freed_memory() {}
