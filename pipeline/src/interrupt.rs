//! Ctrl-C (SIGINT, and SIGTERM as a batch system sends it): the first asks running simulations to
//! stop at their next step and the executor to start nothing more, so the run ends with every
//! completed task cached and nothing half written; a second exits at once, which is just as safe
//! (cache entries appear only complete) but loses the segments in progress.

// The user is told at once what an interrupt does, on stderr.
#![allow(clippy::print_stderr)]

use std::sync::atomic::{AtomicBool, Ordering};

static REQUESTED: AtomicBool = AtomicBool::new(false);

/// Exit code of an interrupted run (128 + SIGINT, the shell's convention).
pub const EXIT_CODE: u8 = 130;

/// Install the handler (once per process; a second call is a no-op).
pub fn install() {
    let installed = ctrlc::set_handler(|| {
        if REQUESTED.swap(true, Ordering::SeqCst) {
            eprintln!("second interrupt: exiting now; the cache holds only complete entries");
            std::process::exit(i32::from(EXIT_CODE));
        }
        eprintln!(
            "interrupt: stopping running tasks at their next step (Ctrl-C again to exit at once)"
        );
    });
    if let Err(e) = installed {
        // Without the handler Ctrl-C still kills the process, which the cache survives too.
        if !matches!(e, ctrlc::Error::MultipleHandlers) {
            eprintln!("warning: no Ctrl-C handler ({e}); an interrupt will kill the run");
        }
    }
}

/// Whether an interrupt asked the run to stop.
pub fn requested() -> bool {
    REQUESTED.load(Ordering::Relaxed)
}
