//! `glide`: the GLIDE command line.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod simulate;

/// GLIDE: multi-agent reinforcement learning for UAV fleets that destroy
/// ground targets while discovering and avoiding hidden mines.
#[derive(Parser)]
#[command(name = "glide", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Simulate one episode and print what happened (the default command).
    Simulate(simulate::Args),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Some(Command::Simulate(args)) => simulate::run(&args),
        None => simulate::run(&simulate::Args::default()),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("glide: error: {e}");
            ExitCode::FAILURE
        }
    }
}
