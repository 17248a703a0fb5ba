//! Progress and cancellation of long computations: one observer type for every front end.
//!
//! A long computation (a shape grid, the diagnosis, a sweep) tells an [`Observer`] what it is
//! doing — a named stage began, or `done` of `total` units of work are finished — and the
//! observer answers whether to go on ([`Flow`]). The CLI's progress bars and Python's Ctrl-C
//! handling are observers; the model is argmin's observers, which see every iteration of a
//! solver and can end it.
//!
//! A computation that is told [`Flow::Stop`] finishes the unit of work in hand, starts no
//! other, and returns [`crate::Error::Cancelled`]; it never returns a partial result as if it
//! were complete. Observers are called from any thread of the computation's pool, so they are
//! `Sync` and should be cheap (a counter, an atomic flag, a rate-limited check).

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

use crate::error::{Error, Result};

/// What a computation tells its observer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Event<'a> {
    /// A named stage began (a step of the diagnosis, an optimisation of a sweep).
    Stage(&'a str),
    /// `done` of `total` units of the computation are finished (grid points, optimisations);
    /// `done` counts up to `total`, in any order of the units.
    Progress {
        /// Units finished so far.
        done: u64,
        /// Units in all.
        total: u64,
    },
}

/// The observer's answer: go on, or stop at the next unit of work.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Flow {
    /// Go on.
    Continue,
    /// Finish the unit in hand, start no other, return [`Error::Cancelled`].
    Stop,
}

/// Watches a computation and may stop it.
pub trait Observer: Sync {
    /// Called at each [`Event`], from any thread of the computation.
    fn observe(&self, event: Event<'_>) -> Flow;
}

/// Watches nothing and never stops.
#[derive(Debug, Clone, Copy, Default)]
pub struct Silent;

impl Observer for Silent {
    fn observe(&self, _event: Event<'_>) -> Flow {
        Flow::Continue
    }
}

impl<F: Fn(Event<'_>) -> Flow + Sync> Observer for F {
    fn observe(&self, event: Event<'_>) -> Flow {
        self(event)
    }
}

/// A flag another thread raises to stop a computation (Python's Ctrl-C handler, a GUI's
/// cancel button): observes [`Flow::Stop`] once [`CancelFlag::cancel`] was called.
#[derive(Debug, Default)]
pub struct CancelFlag(AtomicBool);

impl CancelFlag {
    /// A flag not raised.
    pub fn new() -> Self {
        CancelFlag(AtomicBool::new(false))
    }
    /// Raises the flag.
    pub fn cancel(&self) {
        self.0.store(true, Ordering::Relaxed);
    }
    /// Whether the flag is raised.
    pub fn is_cancelled(&self) -> bool {
        self.0.load(Ordering::Relaxed)
    }
}

impl Observer for CancelFlag {
    fn observe(&self, _event: Event<'_>) -> Flow {
        if self.is_cancelled() {
            Flow::Stop
        } else {
            Flow::Continue
        }
    }
}

/// The computation's side of an observer: counts finished units across threads, remembers a
/// stop, and turns it into [`Error::Cancelled`].
pub struct Watch<'a> {
    observer: &'a dyn Observer,
    done: AtomicU64,
    total: u64,
    stopped: AtomicBool,
}

impl<'a> Watch<'a> {
    /// A watch of `total` units reported to `observer`.
    pub fn new(observer: &'a dyn Observer, total: u64) -> Self {
        Watch {
            observer,
            done: AtomicU64::new(0),
            total,
            stopped: AtomicBool::new(false),
        }
    }

    /// Reports the start of stage `name`; Err([`Error::Cancelled`]) if the observer stops.
    pub fn stage(&self, name: &str) -> Result<()> {
        if self.observer.observe(Event::Stage(name)) == Flow::Stop {
            self.stopped.store(true, Ordering::Relaxed);
        }
        self.check()
    }

    /// Reports one more finished unit; Err([`Error::Cancelled`]) if the observer stops.
    pub fn tick(&self) -> Result<()> {
        let done = self.done.fetch_add(1, Ordering::Relaxed) + 1;
        let event = Event::Progress {
            done,
            total: self.total,
        };
        if self.observer.observe(event) == Flow::Stop {
            self.stopped.store(true, Ordering::Relaxed);
        }
        self.check()
    }

    /// Err([`Error::Cancelled`]) once the observer has stopped the computation (checked before
    /// a unit of work starts).
    pub fn check(&self) -> Result<()> {
        if self.stopped.load(Ordering::Relaxed) {
            Err(Error::Cancelled)
        } else {
            Ok(())
        }
    }

    /// Units finished so far.
    pub fn done(&self) -> u64 {
        self.done.load(Ordering::Relaxed)
    }

    /// Asks the observer again without a new finished unit (it sees the current
    /// [`Event::Progress`]): how a unit that itself takes long — one optimisation of a sweep —
    /// lets a stop reach it. Err([`Error::Cancelled`]) if the observer stops.
    pub fn poll(&self) -> Result<()> {
        let event = Event::Progress {
            done: self.done(),
            total: self.total,
        };
        if self.observer.observe(event) == Flow::Stop {
            self.stopped.store(true, Ordering::Relaxed);
        }
        self.check()
    }

    /// Whether the observer has stopped the computation.
    pub fn stopped(&self) -> bool {
        self.stopped.load(Ordering::Relaxed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Mutex;

    #[test]
    fn a_watch_counts_every_unit_and_stops_when_told() {
        let seen = Mutex::new(Vec::new());
        let stop_at = 3;
        let observer = |e: Event<'_>| {
            seen.lock().expect("lock").push(format!("{e:?}"));
            match e {
                Event::Progress { done, .. } if done >= stop_at => Flow::Stop,
                _ => Flow::Continue,
            }
        };
        let watch = Watch::new(&observer, 5);
        assert!(watch.stage("grid").is_ok());
        assert!(watch.tick().is_ok());
        assert!(watch.tick().is_ok());
        assert!(matches!(watch.tick(), Err(Error::Cancelled)));
        assert!(watch.stopped());
        assert!(matches!(watch.check(), Err(Error::Cancelled)));
        let seen = seen.into_inner().expect("lock");
        assert_eq!(
            seen,
            [
                "Stage(\"grid\")",
                "Progress { done: 1, total: 5 }",
                "Progress { done: 2, total: 5 }",
                "Progress { done: 3, total: 5 }",
            ]
        );
    }

    #[test]
    fn a_cancel_flag_stops_only_once_raised() {
        let flag = CancelFlag::new();
        let watch = Watch::new(&flag, 2);
        assert!(watch.tick().is_ok());
        flag.cancel();
        assert!(matches!(watch.tick(), Err(Error::Cancelled)));
        assert_eq!(Silent.observe(Event::Stage("x")), Flow::Continue);
    }
}
