//! One caller and one helper (the team of a 2-core machine) over the protocol. Each task
//! counts its runs in a loom cell of its own, so loom reports two threads running a task at
//! once, and a task whose run does not happen before the caller reads the counts after `run`
//! returns; the job sits in the protocol's loom facade, which reports a helper reading it
//! after the caller dropped it.
//!
//! A check that fails on the helper while the caller waits in `run` shows loom's message and
//! then ends the test binary with SIGABRT: loom unwinds the caller's stack outside the model,
//! where the drop of `Join` cannot reach loom's atomics and panics a second time.

use std::panic::{AssertUnwindSafe, catch_unwind};
// std's Arc, not loom's: loom's, dropped by a thread that unwinds from a failed check, would
// panic again and abort the tests.
use std::sync::{Arc, Once};

use loom::cell::UnsafeCell;
use loom::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use loom::thread;

use crate::protocol::Shared;

/// Preemptions loom tries per execution, unless `LOOM_MAX_PREEMPTIONS` says otherwise (beyond
/// them a thread gives way only where it waits). Every breakage of the protocol tried so far
/// fails a test at 1 already; with no bound (`LOOM_MAX_PREEMPTIONS=100`) the two-loop test
/// explores 12 520 executions in about a second, at 3 it explores 766.
const PREEMPTIONS: usize = 3;

fn check(model: impl Fn() + Sync + Send + 'static) {
    let mut builder = loom::model::Builder::new();
    builder.preemption_bound.get_or_insert(PREEMPTIONS);
    builder.check(model);
}

/// How many times each task ran.
struct Runs(Vec<UnsafeCell<u32>>);

// SAFETY: loom checks every access of the cells, and fails the test on a race.
unsafe impl Sync for Runs {}

impl Runs {
    fn new(tasks: usize) -> Self {
        Runs((0..tasks).map(|_| UnsafeCell::new(0)).collect())
    }

    fn count(&self, task: usize) {
        // SAFETY: loom checks the access.
        self.0[task].with_mut(|n| unsafe { *n += 1 });
    }

    fn counts(&self) -> Vec<u32> {
        // SAFETY: loom checks the access.
        self.0.iter().map(|c| c.with(|n| unsafe { *n })).collect()
    }
}

/// The epoch of loop `generation` with one helper.
fn epoch(generation: u64) -> u64 {
    generation * 256 + 1
}

/// Helper 0 as the team runs it (round after round), up to the loop of generation `last`.
fn helper(s: &Arc<Shared>, last: u64) -> thread::JoinHandle<()> {
    let s = s.clone();
    thread::spawn(move || {
        let parked = AtomicBool::new(false);
        let mut seen = 0;
        while seen != epoch(last) {
            seen = s.step(0, seen, &parked);
        }
    })
}

/// Two loops of 3 tasks one after the other (the caller's share 0 and 2, the helper's 1): each
/// task runs once per loop, on whichever thread, and `run` returns only after all have run.
#[test]
fn two_loops_run_each_task_once_and_return_after_all() {
    check(|| {
        let s = Arc::new(Shared::new(1));
        let h = helper(&s, 2);
        let runs = Runs::new(3);
        for round in 1..=2 {
            // SAFETY: one caller.
            let panicked = unsafe { s.run(3, 1, &|t| runs.count(t), || {}, || {}) };
            assert!(!panicked);
            assert_eq!(runs.counts(), [round; 3], "loop {round}");
        }
        h.join().unwrap();
    });
}

/// A helper that comes only after the caller has closed the loop to it: the caller runs the
/// helper's task, the helper runs none and does not touch the job, which the caller drops
/// while the helper may be looking at the loop.
#[test]
fn a_late_helper_runs_nothing_and_leaves_the_job_alone() {
    check(|| {
        let s = Arc::new(Shared::new(1));
        let closed = Arc::new(AtomicBool::new(false));
        let h = {
            let (s, closed) = (s.clone(), closed.clone());
            thread::spawn(move || {
                while !closed.load(Ordering::Acquire) {
                    loom::hint::spin_loop();
                }
                let parked = AtomicBool::new(false);
                assert_eq!(s.step(0, 0, &parked), epoch(1));
            })
        };
        let caller = thread::current().id();
        let runs = Runs::new(3);
        let on_helper = AtomicUsize::new(0);
        let job = |t| {
            runs.count(t);
            if thread::current().id() != caller {
                on_helper.fetch_add(1, Ordering::Relaxed);
            }
        };
        // SAFETY: one caller.
        let panicked = unsafe { s.run(3, 1, &job, || {}, || closed.store(true, Ordering::Release)) };
        assert!(!panicked);
        assert!(closed.load(Ordering::Relaxed), "the caller did not take the helper's share");
        assert_eq!(runs.counts(), [1; 3]);
        h.join().unwrap();
        assert_eq!(on_helper.load(Ordering::Relaxed), 0, "the late helper ran a task");
        assert_eq!(runs.counts(), [1; 3]);
    });
}

const PANIC: &str = "task 1 panics (modelled)";

/// Keeps the default panic message off the tests' output for the modelled panic alone.
fn quiet_modelled_panics() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        let default = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if info.payload().downcast_ref::<&str>() != Some(&PANIC) {
                default(info);
            }
        }));
    });
}

/// Task 1 (the helper's share of 2) panics: where the helper ran it, `run` says so (the
/// team raises it again on the caller); where the caller took it over, it unwinds out of
/// `run`, after the join.
#[test]
fn a_panic_in_a_helpers_task_reaches_the_caller() {
    use std::sync::atomic::{AtomicUsize, Ordering};
    quiet_modelled_panics();
    // Executions in which the helper ran task 1, and in which the caller did.
    static ON: [AtomicUsize; 2] = [AtomicUsize::new(0), AtomicUsize::new(0)];
    check(|| {
        let s = Arc::new(Shared::new(1));
        let h = helper(&s, 1);
        let job = |t| {
            if t == 1 {
                std::panic::panic_any(PANIC);
            }
        };
        // SAFETY: one caller.
        let on_caller = match catch_unwind(AssertUnwindSafe(|| unsafe { s.run(2, 1, &job, || {}, || {}) })) {
            Ok(panicked) => {
                assert!(panicked, "task 1 panicked on the helper and run did not say so");
                false
            }
            Err(e) => {
                assert_eq!(e.downcast_ref::<&str>(), Some(&PANIC));
                true
            }
        };
        ON[on_caller as usize].fetch_add(1, Ordering::Relaxed);
        h.join().unwrap();
    });
    let [helper, caller] = ON.each_ref().map(|n| n.load(Ordering::Relaxed));
    assert!(helper > 0 && caller > 0, "task 1 ran on the helper in {helper} executions, on the caller in {caller}");
}
