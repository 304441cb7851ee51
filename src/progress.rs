//! Training progress: a bar on a terminal, plain log lines otherwise, nothing with `--quiet`.

use std::io::IsTerminal;

use indicatif::{ProgressBar, ProgressStyle};
use sacsim_sac::{EvalResult, LogRow};

pub enum Progress {
    Bar(ProgressBar),
    Lines,
    Quiet,
}

fn fmt(v: f64) -> String {
    if v.is_finite() {
        format!("{v:.1}")
    } else {
        "-".into()
    }
}

impl Progress {
    pub fn new(quiet: bool, total: u64, done: u64) -> Self {
        if quiet {
            return Progress::Quiet;
        }
        if !std::io::stdout().is_terminal() {
            return Progress::Lines;
        }
        let bar = ProgressBar::new(total);
        bar.set_style(
            ProgressStyle::with_template("{bar:30.cyan/blue} {pos}/{len} steps  {msg}  ETA {eta}")
                .expect("valid template")
                .progress_chars("=> "),
        );
        bar.set_position(done);
        Progress::Bar(bar)
    }

    pub fn log(&self, row: &LogRow, total: u64) {
        let msg = format!(
            "{:.0} env-steps/s  {:.0} updates/s  return {}  eval {}",
            row.env_steps_per_sec,
            row.updates_per_sec,
            fmt(row.episode_return),
            fmt(row.eval_return)
        );
        match self {
            Progress::Bar(b) => {
                b.set_position(row.step);
                b.set_message(msg);
            }
            Progress::Lines => println!(
                "step {}/{}  {msg}  alpha {:.3}  critic loss {}",
                row.step,
                total,
                row.alpha,
                fmt(row.critic_loss)
            ),
            Progress::Quiet => {}
        }
    }

    pub fn eval(&self, r: &EvalResult) {
        if let Progress::Lines = self {
            println!(
                "eval at step {}: mean return {:.1} +- {:.1} over {} episodes",
                r.step,
                r.mean(),
                r.std(),
                r.returns.len()
            );
        }
    }

    pub fn println(&self, line: &str) {
        match self {
            Progress::Bar(b) => b.println(line),
            Progress::Lines => println!("{line}"),
            Progress::Quiet => {}
        }
    }

    pub fn finish(&self) {
        if let Progress::Bar(b) = self {
            b.finish_and_clear();
        }
    }
}
