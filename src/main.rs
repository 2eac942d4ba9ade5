use clap::Parser;

fn main() -> std::process::ExitCode {
    match lodplan::cli::run(lodplan::cli::Cli::parse()) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("lodplan: error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
