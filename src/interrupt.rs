//! Stopping long calls between their units: a process-wide request that the stages check before
//! each unit (a map's trials, a training, a CVaR map set, a trial) and before each unit's files
//! are written, and that the inner loops (a physics episode's steps, a training's epochs) check
//! to end early. An interrupted unit's result is never written, so the run folder keeps only
//! finished units and a rerun resumes from them.
//!
//! Whoever catches the user's Ctrl-C calls [`request`] (the Python package does, from its
//! signal check, while its call runs on a worker thread). Calls that honour a request hold an
//! [`Scope`] for their duration; the request is withdrawn when the last scope ends, so the next
//! call starts clean. A request stops every scope running in the process.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use crate::error::{Error, Result};

/// A stop request and the scopes that honour it.
struct Flag {
    requested: AtomicBool,
    scopes: AtomicUsize,
}

impl Flag {
    const fn new() -> Flag {
        Flag {
            requested: AtomicBool::new(false),
            scopes: AtomicUsize::new(0),
        }
    }

    fn enter(&'static self) -> Scope {
        self.scopes.fetch_add(1, Ordering::SeqCst);
        Scope(self)
    }
}

/// The process's flag.
static FLAG: Flag = Flag::new();

/// Asks every running stage to stop at its next check.
pub fn request() {
    FLAG.requested.store(true, Ordering::SeqCst);
}

/// Whether a stop was requested (one relaxed atomic load: cheap enough for a physics step).
#[inline]
pub fn requested() -> bool {
    FLAG.requested.load(Ordering::Relaxed)
}

/// `Err(Error::Interrupted)` once a stop was requested.
pub fn check() -> Result<()> {
    if requested() {
        Err(Error::Interrupted)
    } else {
        Ok(())
    }
}

/// A call that honours [`request`]: the request is withdrawn when the last scope ends.
pub struct Scope(&'static Flag);

impl std::fmt::Debug for Scope {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Scope")
    }
}

impl Scope {
    /// Enters a scope.
    pub fn enter() -> Scope {
        FLAG.enter()
    }
}

impl Drop for Scope {
    fn drop(&mut self) {
        if self.0.scopes.fetch_sub(1, Ordering::SeqCst) == 1 {
            self.0.requested.store(false, Ordering::SeqCst);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_request_holds_until_the_last_scope_ends() {
        // A flag of the test's own: the process's would stop the tests running beside it.
        static F: Flag = Flag::new();
        let held = |f: &Flag| f.requested.load(Ordering::SeqCst);
        let a = F.enter();
        let b = F.enter();
        assert!(!held(&F));
        F.requested.store(true, Ordering::SeqCst);
        drop(a);
        assert!(held(&F), "b still runs: the request stands");
        drop(b);
        assert!(!held(&F), "withdrawn with the last scope");
        let _c = F.enter();
        assert!(!held(&F), "the next call starts clean");
        assert!(check().is_ok(), "the process's flag is untouched");
    }
}
