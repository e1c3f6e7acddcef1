//! Cooperative cancellation of long computations: a [`Cancel`] token that
//! every long loop checks at a fixed granularity — one integrator step, one
//! Monte Carlo plant, one tracking instant, one experiment candidate, one
//! calibration iteration, one potential row, one batch item — so that a
//! computation nobody waits for any more stops within microseconds of the
//! token being set.
//!
//! The token is *ambient*: [`Cancel::scope`] makes it the current thread's
//! token while a closure runs, and [`checkpoint`] asks the current one. The
//! numerics keep their signatures, and a caller that installs no token
//! (the CLI, a lab's own Rust code) is never cancelled, so its results are
//! those of an uncancellable run bit for bit. A parallel loop hands the
//! token to its worker threads explicitly: each item runs inside
//! `token.scope(..)` of the [`Cancel::current`] token taken before the loop.
//!
//! Checking is one thread-local read and one relaxed atomic load: no clock,
//! no I/O. Whoever owns the deadline (the server's pool) sets the token.

use std::cell::RefCell;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// A computation was cancelled before it finished: its partial result is
/// meaningless and nobody waits for it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("the computation was cancelled")]
pub struct Cancelled;

/// A cancellation token; cheap to clone (clones share one flag).
#[derive(Debug, Clone, Default)]
pub struct Cancel {
    flag: Arc<AtomicBool>,
}

thread_local! {
    /// The token of the computation running on this thread, if any.
    static CURRENT: RefCell<Option<Cancel>> = const { RefCell::new(None) };
}

/// Restores the thread's previous token when a scope ends (also on unwind).
struct Restore(Option<Cancel>);

impl Drop for Restore {
    fn drop(&mut self) {
        let previous = self.0.take();
        CURRENT.with(|c| *c.borrow_mut() = previous);
    }
}

impl Cancel {
    /// A fresh token, not cancelled.
    pub fn new() -> Self {
        Self::default()
    }

    /// Ask every computation holding this token to stop.
    pub fn cancel(&self) {
        self.flag.store(true, Ordering::Relaxed);
    }

    /// Whether [`Cancel::cancel`] was called.
    pub fn is_cancelled(&self) -> bool {
        self.flag.load(Ordering::Relaxed)
    }

    /// Run `f` with this token as the current thread's (see [`checkpoint`]),
    /// restoring the previous one afterwards.
    pub fn scope<T>(&self, f: impl FnOnce() -> T) -> T {
        let previous = CURRENT.with(|c| c.borrow_mut().replace(self.clone()));
        let _restore = Restore(previous);
        f()
    }

    /// The current thread's token: the one of the innermost
    /// [`Cancel::scope`], or a token nobody can cancel outside any scope.
    /// A parallel loop takes it before it starts and scopes each item in it.
    pub fn current() -> Cancel {
        CURRENT.with(|c| c.borrow().clone()).unwrap_or_default()
    }
}

/// `Err(Cancelled)` when the current thread's token (see [`Cancel::scope`])
/// is cancelled; always `Ok` outside any scope. Long loops call it once per
/// unit of work.
pub fn checkpoint() -> Result<(), Cancelled> {
    let cancelled = CURRENT.with(|c| c.borrow().as_ref().is_some_and(Cancel::is_cancelled));
    if cancelled { Err(Cancelled) } else { Ok(()) }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn outside_any_scope_nothing_is_cancelled() {
        assert_eq!(checkpoint(), Ok(()));
        assert!(!Cancel::current().is_cancelled());
    }

    #[test]
    fn a_scope_sees_its_token_and_restores_the_previous_one() {
        let outer = Cancel::new();
        let inner = Cancel::new();
        inner.cancel();
        outer.scope(|| {
            assert_eq!(checkpoint(), Ok(()));
            inner.scope(|| assert_eq!(checkpoint(), Err(Cancelled)));
            assert_eq!(checkpoint(), Ok(()));
            outer.cancel();
            assert_eq!(checkpoint(), Err(Cancelled));
            assert!(Cancel::current().is_cancelled());
        });
        assert_eq!(checkpoint(), Ok(()));
    }

    #[test]
    fn clones_share_the_flag_across_threads() {
        let token = Cancel::new();
        let seen = token.clone();
        let worker = std::thread::spawn(move || {
            seen.scope(|| {
                while checkpoint().is_ok() {
                    std::hint::spin_loop();
                }
            })
        });
        token.cancel();
        worker.join().unwrap();
    }

    #[test]
    fn a_panicking_scope_restores_the_previous_token() {
        let token = Cancel::new();
        token.cancel();
        let r = std::panic::catch_unwind(|| token.scope(|| panic!("boom")));
        assert!(r.is_err());
        assert_eq!(checkpoint(), Ok(()));
    }
}
