//! The `biomcap` command line: parse arguments, dispatch to the library, map errors to exit codes
//! (0 ok, 1 error, 2 usage — from clap —, 3 finished with data loss).

use std::process::ExitCode;

use clap::Parser;

mod cli;

fn main() -> ExitCode {
    let cli = cli::Cli::parse();
    match cli::run(cli) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(1)
        }
    }
}
