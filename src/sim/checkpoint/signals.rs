//! SIGINT and SIGTERM: the first sets a flag that the run loop reads after
//! each step (it writes a checkpoint and stops); a second one exits at once.
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, LazyLock, Once};

use signal_hook::consts::{SIGINT, SIGTERM};
use signal_hook::{flag, low_level};

/// Exit code of `grainbox run` stopped by SIGINT/SIGTERM after writing a
/// checkpoint (0 done, 2 bad input, 3 failed run).
pub const EXIT_INTERRUPTED: u8 = 4;

/// What the handlers set: whether a signal came, and which (0: none).
struct Flags {
    any: Arc<AtomicBool>,
    which: Arc<AtomicUsize>,
}

static FLAGS: LazyLock<Flags> = LazyLock::new(|| Flags {
    any: Arc::new(AtomicBool::new(false)),
    which: Arc::new(AtomicUsize::new(0)),
});

static INSTALL: Once = Once::new();

/// Install handlers for SIGINT and SIGTERM that only set a flag: the run
/// loop writes a checkpoint after the current step and stops. A second
/// signal exits at once (code 128 + signal; the last checkpoint on disk is
/// intact since checkpoints are written to a temporary file and renamed).
/// Installs once per process; later calls do nothing.
pub fn install_signal_handlers() {
    INSTALL.call_once(|| {
        for sig in [SIGINT, SIGTERM] {
            if let Err(e) = install(sig) {
                eprintln!(
                    "warning: cannot install a handler for {}: {e}",
                    signal_name(sig)
                );
            }
        }
    });
}

/// The actions for `sig`, in the order they run: exit if an earlier signal
/// came, then record this one.
fn install(sig: i32) -> std::io::Result<()> {
    let f = &*FLAGS;
    flag::register_conditional_shutdown(sig, 128 + sig, Arc::clone(&f.any))?;
    flag::register_usize(sig, Arc::clone(&f.which), sig as usize)?;
    flag::register(sig, Arc::clone(&f.any))?;
    Ok(())
}

/// The signal received since the handlers were installed, if any.
pub fn interrupt_requested() -> Option<i32> {
    match FLAGS.which.load(Ordering::SeqCst) {
        0 => None,
        s => i32::try_from(s).ok(),
    }
}

/// Name of a signal number (for messages): `SIGINT`, `SIGTERM`, or
/// `signal N`.
pub fn signal_name(sig: i32) -> String {
    low_level::signal_name(sig).map_or_else(|| format!("signal {sig}"), str::to_string)
}
