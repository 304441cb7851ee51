//! `sacsim`: train, evaluate, replay and benchmark Soft Actor-Critic agents on sacsim's
//! environments, and inspect URDF robots.

mod bench;
mod cli;
mod envs;
mod eval;
mod export;
mod plots;
mod progress;
mod replay;
mod rollout;
mod run_dir;
mod train;
mod urdf;

use clap::Parser;

/// Exit code of a training run stopped by Ctrl-C (after its final checkpoint was saved).
pub const EXIT_INTERRUPTED: i32 = 130;

fn main() {
    // Rust ignores SIGPIPE, so printing to a closed pipe (`sacsim eval RUN | head -1`) would
    // panic; with the default action the process ends quietly, as every Unix tool does.
    // SAFETY: called first, before any thread exists; SIG_DFL is a valid disposition.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let args = cli::Cli::parse();
    let result = match args.command {
        cli::Command::Train(a) => train::run(a),
        cli::Command::Eval(a) => eval::run(a),
        cli::Command::Export(a) => export::run(a),
        cli::Command::Replay(a) => replay::run(a),
        cli::Command::Rollout(a) => rollout::run(a),
        cli::Command::Bench(a) => bench::run(a),
        cli::Command::Robot(a) => urdf::run(a),
        cli::Command::Envs(a) => envs::run(a),
    };
    match result {
        Ok(code) => std::process::exit(code),
        Err(e) => {
            let chain: Vec<String> = e.chain().map(|c| c.to_string()).collect();
            eprintln!("error: {}", chain.join(": "));
            std::process::exit(1);
        }
    }
}
