//! Wall-clock time per phase of the update, for the README's breakdown: compiled in only with
//! the `phase-timing` feature; without it every call is empty and the clock has no size.

#[cfg(feature = "phase-timing")]
use std::sync::atomic::{AtomicU64, Ordering};

/// The phases of one update, in the order they run (the value variant skips the ones it has
/// not).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(usize)]
pub enum Phase {
    /// The policy's noise, the actor's forward passes (on `s`, and on `s'` for twin-Q).
    ActorForward,
    /// Sampling `a~` (and `a'`) from the actor's output; the critics' input rows.
    Sample,
    /// The target networks' forward (twin-Q: both target critics on `s'`; value variant:
    /// Q(s, a~), V(s) and V_target(s')).
    TargetForward,
    /// The regression targets from those values.
    Targets,
    /// Each critic's (and the value network's) regression with its Adam step, and the twin-Q
    /// critics' forward at `a~`.
    CriticFit,
    /// The actor loss.
    ActorLoss,
    /// The actor loss's gradient back to each critic's action input.
    CriticInputGradient,
    /// The tanh-Gaussian head's and the actor's backward.
    ActorBackward,
    /// The actor's Adam step and the temperature's.
    ActorStep,
    /// Polyak averaging of the targets.
    TargetUpdate,
}

/// Every phase with its name, in order.
pub const PHASES: [(Phase, &str); 10] = [
    (Phase::ActorForward, "actor forward"),
    (Phase::Sample, "policy sample"),
    (Phase::TargetForward, "target forward"),
    (Phase::Targets, "targets"),
    (Phase::CriticFit, "critic fit"),
    (Phase::ActorLoss, "actor loss"),
    (Phase::CriticInputGradient, "critic input gradient"),
    (Phase::ActorBackward, "actor backward"),
    (Phase::ActorStep, "actor and temperature step"),
    (Phase::TargetUpdate, "target update"),
];

#[cfg(feature = "phase-timing")]
static NANOS: [AtomicU64; 10] = [const { AtomicU64::new(0) }; 10];

/// Marks the end of phases on the updating thread: each [`PhaseClock::mark`] adds the time
/// since the previous mark to its phase's total.
#[derive(Debug)]
pub(crate) struct PhaseClock {
    #[cfg(feature = "phase-timing")]
    last: std::time::Instant,
}

impl PhaseClock {
    /// A clock that starts now.
    #[inline(always)]
    pub fn start() -> Self {
        PhaseClock {
            #[cfg(feature = "phase-timing")]
            last: std::time::Instant::now(),
        }
    }

    /// The phase `phase` ends now.
    #[inline(always)]
    pub fn mark(&mut self, phase: Phase) {
        #[cfg(feature = "phase-timing")]
        {
            let now = std::time::Instant::now();
            let ns = (now - self.last).as_nanos() as u64;
            NANOS[phase as usize].fetch_add(ns, Ordering::Relaxed);
            self.last = now;
        }
        #[cfg(not(feature = "phase-timing"))]
        let _ = phase;
    }
}

/// Seconds spent in each phase since the last [`reset`], in [`PHASES`] order; `None` without
/// the `phase-timing` feature.
pub fn totals() -> Option<Vec<(&'static str, f64)>> {
    #[cfg(feature = "phase-timing")]
    {
        Some(
            PHASES
                .iter()
                .map(|&(p, name)| {
                    (
                        name,
                        NANOS[p as usize].load(Ordering::Relaxed) as f64 * 1e-9,
                    )
                })
                .collect(),
        )
    }
    #[cfg(not(feature = "phase-timing"))]
    None
}

/// Zeroes the phase totals.
pub fn reset() {
    #[cfg(feature = "phase-timing")]
    for n in &NANOS {
        n.store(0, Ordering::Relaxed);
    }
}
