//! Finishing on the CPU when the GPU fails (`--backend auto`): a batch whose GPU run fails (a
//! lost device, a failed submission, an out-of-memory) is run again on the f64 reference, and
//! so is every later batch of the process; the failure is kept for the output's metadata
//! (`fallback_to_cpu`). With `--backend gpu` a failure stays an error.
//!
//! `FRICTIONMAP_INJECT_GPU_FAILURE=N` makes the N-th GPU batch of the process (from 1) fail, so
//! that the path can be tested without breaking a device.

use crate::error::Error;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Mutex;

static ALLOWED: AtomicBool = AtomicBool::new(false);
static GPU_BATCHES: AtomicUsize = AtomicUsize::new(0);
static FAILURE: Mutex<Option<String>> = Mutex::new(None);

/// Lets GPU failures finish on the CPU (set where the user chose `--backend auto`).
pub fn allow(yes: bool) {
    ALLOWED.store(yes, Ordering::SeqCst);
}

/// Why the process moved to the CPU, if it did.
pub fn failure() -> Option<String> {
    FAILURE.lock().map(|f| f.clone()).unwrap_or(None)
}

/// Whether later batches go straight to the CPU (the GPU already failed).
pub fn fell_back() -> bool {
    failure().is_some()
}

/// The injected failure of the GPU batch about to run, if one is asked for.
pub fn injected() -> Result<(), Error> {
    let n = GPU_BATCHES.fetch_add(1, Ordering::SeqCst) + 1;
    match std::env::var("FRICTIONMAP_INJECT_GPU_FAILURE")
        .ok()
        .and_then(|v| v.trim().parse::<usize>().ok())
    {
        Some(at) if n >= at => Err(Error::gpu(format!(
            "injected device failure at GPU batch {n} (FRICTIONMAP_INJECT_GPU_FAILURE={at})"
        ))),
        _ => Ok(()),
    }
}

/// A GPU batch failed with `e`: the CPU takes over when allowed (and says so once on standard
/// error); otherwise the error stands.
pub fn take_over(e: Error) -> Result<(), Error> {
    use crate::error::ErrorKind;
    if !ALLOWED.load(Ordering::SeqCst)
        || !matches!(e.kind, ErrorKind::Gpu | ErrorKind::GpuOutOfMemory)
    {
        return Err(e);
    }
    let mut f = FAILURE.lock().map_err(|_| e.clone())?;
    if f.is_none() {
        crate::say!(
            "warning: the GPU failed ({}); the remaining batches run on the CPU reference (the metadata says so)",
            e.message
        );
        *f = Some(e.message);
    }
    Ok(())
}
