//! A fork–join for the pair loops of one time step: helper threads that wait for the next loop
//! by spinning, so that a loop of 50 µs can be split over the cores.
//!
//! A time step of the paper's scene is 60–130 µs, of which the dipole pair loop is most; the
//! rest (contacts, the integrator) runs on one thread in between. rayon's idle workers sleep
//! after a few dozen `sched_yield` rounds, and waking them again costs more than half the loop
//! would save: on 2 cores, the 31 000-pair loop of the 4-diameter cutoff runs slower on two
//! rayon threads than on one. Here a helper that has just finished a loop spins on an atomic
//! for up to [`SPIN`](protocol::SPIN) before it parks (yielding its core between looks after [`SPIN_HOT`](protocol::SPIN_HOT)), so
//! in a run of steps it is always awake for the next loop and starts within a fraction of a
//! microsecond.
//!
//! (fork_union on crates.io does the same but builds a C++ library and its workers spin until
//! told to sleep; this module is a few dozen lines, parks by itself, and follows rayon's thread
//! count.)
//!
//! A helper that is not running when a loop is published (the machine has more runnable threads
//! than cores, and the OS has put it aside) must not hold the loop up for a time slice: each
//! helper takes part in a loop only by entering it, and the caller, once its own tasks are
//! done, closes the loop to every helper that has not entered and runs their tasks itself. (On a
//! 2-core machine with another 2-thread job running, an implicit step of the paper's scene takes
//! 0.7–1.2 ms so, against 2.8–7.5 ms waiting for such a helper, and 0.6–0.75 ms alone.)
//!
//! [`run`] executes `tasks` closures `f(0) … f(tasks − 1)`; each index runs exactly once, on the
//! calling thread or on a helper. Callers make each task write only its own output, so the
//! result does not depend on which thread ran which task, nor on how many there were. The team
//! takes part only up to `rayon::current_num_threads()` threads (a 1-thread rayon pool runs
//! every task on the caller), and one loop at a time: a second caller that finds the team busy
//! runs its tasks itself.
//!
//! The part that races (the atomics of a loop, a helper's step, the caller's publish, close and
//! join) is `protocol.rs`, which the crate `loom/` at the repository root compiles alone against
//! loom and model-checks for one caller and one helper: over two loops every task runs exactly
//! once and `run` returns only after all have run, a helper that comes after the caller closed
//! its share runs nothing and never reads the dropped job, and a task's panic on the helper
//! reaches the caller. Run it with `cargo test --release --manifest-path loom/Cargo.toml` (CI
//! does); waiting helpers never park under loom, so the park and unpark handshake is not in it.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, OnceLock};
use std::thread::Thread;
use std::time::Instant;

mod protocol;

#[cfg(test)]
use protocol::SPIN;
use protocol::Shared;

struct Helper {
    thread: Thread,
    parked: Arc<AtomicBool>,
}

struct Team {
    shared: Arc<Shared>,
    helpers: Vec<Helper>,
    /// One loop at a time.
    busy: Mutex<()>,
}

fn team() -> &'static Team {
    static TEAM: OnceLock<Team> = OnceLock::new();
    TEAM.get_or_init(|| {
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        let most = cores.saturating_sub(1).min(255);
        let shared = Arc::new(Shared::new(most));
        let mut helpers = Vec::new();
        for id in 0..most {
            let parked = Arc::new(AtomicBool::new(false));
            let (s, p) = (shared.clone(), parked.clone());
            let spawned = std::thread::Builder::new().name(format!("mrbench-team-{id}")).spawn(move || helper(id, &s, &p));
            match spawned {
                Ok(h) => helpers.push(Helper { thread: h.thread().clone(), parked }),
                // Without a helper the loops run on the caller: slower, the same result.
                Err(_) => break,
            }
        }
        Team { shared, helpers, busy: Mutex::new(()) }
    })
}

/// Helper `id`'s thread: one loop after the other, for as long as the process runs.
fn helper(id: usize, s: &Shared, parked: &AtomicBool) {
    let mut seen = 0u64;
    loop {
        seen = s.step(id, seen, parked);
    }
}

/// Run `f(0)`, …, `f(tasks − 1)`, each once, over the calling thread and up to
/// `rayon::current_num_threads() − 1` helpers; returns when all have finished. A panic in a
/// task is raised again on the caller.
pub fn run(tasks: usize, f: &(dyn Fn(usize) + Sync)) {
    let serial = || (0..tasks).for_each(f);
    let want = rayon::current_num_threads().min(tasks).saturating_sub(1);
    if want == 0 {
        return serial();
    }
    let t = team();
    // A busy team runs this loop on the caller. A poisoned lock (a task panicked under it
    // earlier) still guards nothing but the turn: take it.
    let _guard = match t.busy.try_lock() {
        Ok(g) => g,
        Err(std::sync::TryLockError::Poisoned(p)) => p.into_inner(),
        Err(std::sync::TryLockError::WouldBlock) => return serial(),
    };
    let helpers = want.min(t.helpers.len());
    if helpers == 0 {
        return serial();
    }
    let wake = || {
        for h in &t.helpers[..helpers] {
            if h.parked.load(Ordering::SeqCst) {
                h.thread.unpark();
            }
        }
    };
    let took_over = || {};
    // SAFETY: the busy lock is held, so this is the team's one loop.
    if unsafe { t.shared.run(tasks, helpers, f, wake, took_over) } {
        panic!("a task of a team loop panicked on a helper thread");
    }
}

/// [`run`] over the items of a slice, each task given its index and its item alone.
pub fn for_each_mut<T: Send>(items: &mut [T], f: impl Fn(usize, &mut T) + Sync) {
    for_each_mut_then(true, items, f, None);
}

/// [`for_each_mut`] over the team when `on_team`, else on the caller in order: the same
/// calls, so the same result either way.
pub fn for_each_mut_if<T: Send>(on_team: bool, items: &mut [T], f: impl Fn(usize, &mut T) + Sync) {
    for_each_mut_then(on_team, items, f, None);
}

/// [`for_each_mut_if`] with one more task, `extra`, after the items' (task index
/// `items.len()`: with two threads, on the caller's share when that index is even).
pub fn for_each_mut_then<T: Send>(
    on_team: bool,
    items: &mut [T],
    f: impl Fn(usize, &mut T) + Sync,
    extra: Option<&(dyn Fn() + Sync)>,
) {
    if !on_team {
        items.iter_mut().enumerate().for_each(|(t, item)| f(t, item));
        extra.into_iter().for_each(|x| x());
        return;
    }
    // Each item behind its own lock, taken once by the one task that owns it: safe code
    // for disjoint mutable access, at one uncontended lock per task.
    let cells: Vec<Mutex<&mut T>> = items.iter_mut().map(Mutex::new).collect();
    run(cells.len() + usize::from(extra.is_some()), &|t| match cells.get(t) {
        Some(cell) => f(t, &mut cell.lock().unwrap_or_else(|e| e.into_inner())),
        None => extra.into_iter().for_each(|x| x()),
    });
}

/// Where a loop that runs once a step goes: over the team, or on the calling thread alone,
/// whichever made the steps shorter when both were last timed. Which one is faster depends on
/// the machine as much as on the loop. On two vCPUs that share one core's vector units, the
/// paper's scene with a far sum every 16 steps from its late state takes 5.6–6.3 µs a step
/// *less* on two threads than on one with the contact loop on the caller, and 18–19 µs *more*
/// with it over the team (3000 and 10 000 spheres the same way round): the helper's share
/// gains less than its spinning after the loop costs the caller's thread beside it. Where each
/// thread has a core of its own the team wins once a loop is a few tens of µs.
///
/// The choice is timed, not guessed: every [`Placement::PERIOD`] calls a trial alternates runs
/// of [`Placement::RUN`] calls on the caller and on the team ([`Placement::TRIAL`] calls in
/// all) and measures each call's interval to the next (the whole step, so what the helpers'
/// spinning costs the steps' other work counts too), leaving out the first call of each run;
/// the place with the smaller median interval is kept until the next trial. The result does
/// not depend on the place: the loop's tasks each write their own output.
#[derive(Clone, Debug, Default)]
pub struct Placement {
    calls: u64,
    /// When the last call started, and whether it ran on the team.
    last: Option<(Instant, bool)>,
    /// The trial's intervals, ns: [on the caller, on the team].
    samples: [Vec<u64>; 2],
    team: bool,
}

impl Placement {
    /// Calls from one trial to the next.
    pub const PERIOD: u64 = 4096;
    /// Calls in one place before the trial switches.
    pub const RUN: u64 = 8;
    /// Calls in a trial: four runs in each place.
    pub const TRIAL: u64 = 8 * Self::RUN;

    /// Whether this call of the loop runs on the team; call it once per loop, as it starts.
    /// With one thread (the team would run it on the caller anyway) it is always `false`.
    pub fn on_team(&mut self) -> bool {
        if rayon::current_num_threads() < 2 {
            // No interval spans a call that was not placed.
            self.last = None;
            return false;
        }
        self.next(Instant::now())
    }

    fn next(&mut self, now: Instant) -> bool {
        let phase = self.calls % Self::PERIOD;
        if let Some((then, team)) = self.last {
            // The interval of the last call, a trial call that did not open its run.
            let before = phase.wrapping_sub(1) % Self::PERIOD;
            if before < Self::TRIAL && !before.is_multiple_of(Self::RUN) {
                self.samples[team as usize].push(now.saturating_duration_since(then).as_nanos() as u64);
            }
        }
        if phase == Self::TRIAL {
            let [caller, team] = &mut self.samples;
            self.team = median(team) < median(caller);
            caller.clear();
            team.clear();
        }
        let team = if phase < Self::TRIAL { (phase / Self::RUN) % 2 == 1 } else { self.team };
        self.calls += 1;
        self.last = Some((now, team));
        team
    }

    /// The place chosen by the last trial (the caller before the first).
    #[cfg(test)]
    pub fn chosen_team(&self) -> bool {
        self.team
    }
}

/// The median of `v` (sorted in place); `u64::MAX` when empty.
fn median(v: &mut [u64]) -> u64 {
    v.sort_unstable();
    v.get(v.len() / 2).copied().unwrap_or(u64::MAX)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::AtomicUsize;
    use std::time::Duration;

    #[test]
    fn every_task_runs_once_whatever_the_thread_count() {
        for threads in [1, 2, 4] {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| {
                for tasks in [0, 1, 3, 64] {
                    let hits: Vec<AtomicUsize> = (0..tasks).map(|_| AtomicUsize::new(0)).collect();
                    for _ in 0..50 {
                        run(tasks, &|t| {
                            hits[t].fetch_add(1, Ordering::Relaxed);
                        });
                    }
                    assert!(hits.iter().all(|h| h.load(Ordering::Relaxed) == 50), "{threads} threads, {tasks} tasks");
                }
            });
        }
    }

    #[test]
    fn a_panic_in_a_task_reaches_the_caller_and_later_loops_run() {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
        pool.install(|| {
            for bad in [0, 1] {
                let r = std::panic::catch_unwind(|| {
                    run(2, &|t| {
                        if t == bad {
                            panic!("task {t}");
                        }
                    })
                });
                assert!(r.is_err(), "task {bad} panicked");
            }
            let sum = AtomicUsize::new(0);
            run(8, &|t| {
                sum.fetch_add(t, Ordering::Relaxed);
            });
            assert_eq!(sum.load(Ordering::Relaxed), 28);
        });
    }

    /// A helper that does not come runs nothing: the caller closes the loop to it and runs its
    /// tasks, every task once, and does not wait for it; the next loop has the helper again.
    #[test]
    fn a_helper_that_does_not_come_does_not_hold_the_loop() {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
        pool.install(|| {
            if team().helpers.is_empty() {
                return;
            }
            let caller = std::thread::current().id();
            let on_caller = |held: bool| {
                protocol::HOLD_HELPERS.store(held, Ordering::Release);
                let hits: Vec<AtomicUsize> = (0..8).map(|_| AtomicUsize::new(0)).collect();
                let mine = AtomicUsize::new(0);
                run(8, &|t| {
                    if !held {
                        // Long enough for a spinning helper to enter.
                        std::thread::sleep(Duration::from_millis(2));
                    }
                    hits[t].fetch_add(1, Ordering::Relaxed);
                    mine.fetch_add((std::thread::current().id() == caller) as usize, Ordering::Relaxed);
                });
                protocol::HOLD_HELPERS.store(false, Ordering::Release);
                assert!(hits.iter().all(|h| h.load(Ordering::Relaxed) == 1), "held {held}");
                mine.load(Ordering::Relaxed)
            };
            assert_eq!(on_caller(true), 8, "a held helper ran a task");
            // Released, the helper takes its share again (it may be parked: give it the time).
            let shared = (0..20).any(|_| on_caller(false) < 8);
            assert!(shared, "the helper never came back");
        });
    }

    #[test]
    fn a_parked_team_wakes_for_the_next_loop() {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
        pool.install(|| {
            let sum = AtomicUsize::new(0);
            run(8, &|t| {
                sum.fetch_add(t, Ordering::Relaxed);
            });
            std::thread::sleep(SPIN * 4);
            run(8, &|t| {
                sum.fetch_add(t, Ordering::Relaxed);
            });
            assert_eq!(sum.load(Ordering::Relaxed), 56);
        });
    }

    /// The trial's schedule (runs of `RUN` calls alternating caller and team); the place with
    /// the shorter median interval wins, and stays until the next trial, which alternates again.
    #[test]
    fn placement_keeps_the_place_whose_steps_were_shorter() {
        for team_faster in [false, true] {
            let mut p = Placement::default();
            let mut now = Instant::now();
            let mut places = Vec::new();
            for call in 0..Placement::PERIOD + Placement::TRIAL + 10 {
                let team = p.next(now);
                places.push(team);
                // Steps of 10 µs in one place and 12 µs in the other, and one long step of
                // either now and then (a metrics row): the median ignores it.
                let ns = if call % 13 == 5 {
                    900_000
                } else if team == team_faster {
                    10_000
                } else {
                    12_000
                };
                now += Duration::from_nanos(ns);
            }
            let trial = Placement::TRIAL as usize;
            for (c, &team) in places[..trial].iter().enumerate() {
                assert_eq!(team, (c as u64 / Placement::RUN) % 2 == 1, "call {c} of the trial");
            }
            assert!(places[trial..Placement::PERIOD as usize].iter().all(|&t| t == team_faster), "team faster: {team_faster}");
            assert_eq!(p.chosen_team(), team_faster);
            // The next trial alternates again.
            assert_ne!(places[Placement::PERIOD as usize + Placement::RUN as usize], places[Placement::PERIOD as usize]);
        }
    }
}
