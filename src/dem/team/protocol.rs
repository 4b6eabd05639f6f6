//! The part of the team that races: the loop a caller publishes through atomics, a helper's
//! step (wait for the next loop, enter it, run its share, say it is done) and the caller's side
//! (publish, run its share, close the loop to the helpers that have not entered and run their
//! shares, wait for those that have, drop the job).
//!
//! It uses nothing of the crate, only the facade [`sync`]: std's atomics, threads and clock in
//! the crate, loom's under `--cfg loom`, where the crate `loom/` at the repository root compiles
//! this file alone and model-checks it. Under loom no time passes, so a waiting helper spins
//! (each look a yield to loom) and never parks: loom takes a SeqCst access for AcqRel, and the
//! park handshake (`parked` stored then `epoch` loaded by the helper, `epoch` stored then
//! `parked` loaded by the caller) needs SeqCst's single order, which loom would not give it.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::time::Duration;

use sync::{AtomicBool, AtomicPtr, AtomicU64, AtomicUsize, Cell, Held, Instant, Ordering, park, spin_loop, yield_now};

/// How long a helper spins for the next loop before it parks.
pub const SPIN: Duration = Duration::from_micros(500);

/// For how much of [`SPIN`] it spins on the CPU alone; after that it yields between looks, so
/// that other threads on its core (rayon's, building a neighbour list) run while it waits.
pub const SPIN_HOT: Duration = Duration::from_micros(50);

/// What the protocol takes from outside: std's atomics, threads and clock, or loom's.
mod sync {
    #[cfg(not(loom))]
    pub(super) use std::{
        hint::spin_loop,
        sync::atomic::{AtomicBool, AtomicPtr, AtomicU64, AtomicUsize, Ordering},
        thread::{park, yield_now},
        time::Instant,
    };

    #[cfg(loom)]
    pub(super) use loom::{
        hint::spin_loop,
        sync::atomic::{AtomicBool, AtomicPtr, AtomicU64, AtomicUsize, Ordering},
        thread::{park, yield_now},
    };

    /// The value a published pointer points to: the value itself.
    #[cfg(not(loom))]
    pub(super) type Cell<T> = T;

    /// A box of a [`Cell`], freed when dropped.
    #[cfg(not(loom))]
    pub(super) struct Held<T>(Box<T>);

    #[cfg(not(loom))]
    impl<T: Copy> Held<T> {
        pub(super) fn new(value: T) -> Self {
            Held(Box::new(value))
        }

        pub(super) fn ptr(&self) -> *mut Cell<T> {
            &*self.0 as *const T as *mut T
        }
    }

    /// The value behind a pointer from [`Held::ptr`].
    ///
    /// # Safety
    /// Its [`Held`] has not been dropped.
    #[cfg(not(loom))]
    pub(super) unsafe fn read<T: Copy>(p: *const Cell<T>) -> T {
        unsafe { *p }
    }

    /// No time passes under loom: a waiting helper never parks.
    #[cfg(loom)]
    pub(super) struct Instant;

    #[cfg(loom)]
    impl Instant {
        pub(super) fn now() -> Self {
            Instant
        }

        pub(super) fn elapsed(&self) -> std::time::Duration {
            std::time::Duration::ZERO
        }
    }

    /// Under loom the value sits in a loom cell that [`Held`]'s drop empties (a write), and its
    /// memory stays: a [`read`] the drop does not happen before is a race loom reports, one
    /// after it finds the cell empty.
    #[cfg(loom)]
    pub(super) type Cell<T> = loom::cell::UnsafeCell<Option<T>>;

    #[cfg(loom)]
    pub(super) struct Held<T>(*mut Cell<T>);

    #[cfg(loom)]
    impl<T: Copy> Held<T> {
        pub(super) fn new(value: T) -> Self {
            Held(Box::into_raw(Box::new(loom::cell::UnsafeCell::new(Some(value)))))
        }

        pub(super) fn ptr(&self) -> *mut Cell<T> {
            self.0
        }
    }

    #[cfg(loom)]
    impl<T> Drop for Held<T> {
        fn drop(&mut self) {
            // Not while a task's panic unwinds the caller: a race found here would be a second
            // panic, which aborts the tests.
            if !std::thread::panicking() {
                // SAFETY: the box is never freed (one small leak per modelled loop).
                unsafe { (*self.0).with_mut(|v| *v = None) };
            }
        }
    }

    /// # Safety
    /// `p` is null or from [`Held::ptr`] (whose memory loom never frees).
    #[cfg(loom)]
    pub(super) unsafe fn read<T: Copy>(p: *const Cell<T>) -> T {
        assert!(!p.is_null(), "a helper read the job pointer after the caller cleared it");
        // SAFETY: see above; loom checks the access.
        unsafe { (*p).with(|v| (*v).expect("a helper read the job after the caller dropped it")) }
    }
}

type Job = dyn Fn(usize) + Sync;

/// The loop being run: the job (its borrow's lifetime erased while it is published) and its
/// task count.
pub(super) struct Shared {
    /// Published by the caller for each loop: a generation count times 256 plus the number of
    /// helpers taking part (the first ones), read by a helper in one load.
    epoch: AtomicU64,
    /// A `*const Job` boxed once per loop, valid while a helper that entered the loop has not
    /// finished it (written before `epoch`).
    job: AtomicPtr<Cell<&'static Job>>,
    tasks: AtomicUsize,
    /// Per helper: the generation it may enter, times 4, plus [`OPEN`], [`ENTERED`] or
    /// [`CLOSED`]. Whoever moves it off `OPEN` first — the helper entering, the caller closing —
    /// decides who runs that helper's tasks.
    slots: Vec<AtomicU64>,
    /// Per helper: the last generation it finished (after entering it).
    done: Vec<AtomicU64>,
    panicked: AtomicBool,
}

const OPEN: u64 = 0;
const ENTERED: u64 = 1;
const CLOSED: u64 = 2;

/// Test hook: helpers that see a loop wait here before entering it (a helper the OS has not
/// scheduled).
#[cfg(all(test, not(loom)))]
pub(super) static HOLD_HELPERS: AtomicBool = AtomicBool::new(false);

/// Run the tasks of member `member` of `members`: `member`, `member + members`, … Each task
/// stays on the same thread from one loop to the next, so the buffers it writes stay in that
/// core's cache (claiming tasks as they come would move them between the cores, at a cost of a
/// quarter of the loop).
fn work(s: &Shared, member: usize, members: usize, job: &(dyn Fn(usize) + Sync + '_)) {
    let tasks = s.tasks.load(Ordering::Acquire);
    (member..tasks).step_by(members).for_each(job);
}

impl Shared {
    /// The loops of a team of `helpers` helpers (at most 255), before the first.
    pub(super) fn new(helpers: usize) -> Shared {
        Shared {
            epoch: AtomicU64::new(0),
            job: AtomicPtr::new(std::ptr::null_mut()),
            tasks: AtomicUsize::new(0),
            slots: (0..helpers).map(|_| AtomicU64::new(CLOSED)).collect(),
            done: (0..helpers).map(|_| AtomicU64::new(0)).collect(),
            panicked: AtomicBool::new(false),
        }
    }

    /// One round of helper `id`: wait for a loop after the one of epoch `seen` (spinning, then
    /// parked with `parked` set), and take part in it if `id` is among its helpers and the
    /// caller has not closed it to `id`. Returns the loop's epoch, the next round's `seen`.
    pub(super) fn step(&self, id: usize, seen: u64, parked: &AtomicBool) -> u64 {
        let epoch = self.wait(seen, parked);
        if id >= (epoch % 256) as usize {
            return epoch;
        }
        // Enter this loop, unless the caller has closed it to this helper already.
        #[cfg(all(test, not(loom)))]
        while HOLD_HELPERS.load(Ordering::Acquire) {
            yield_now();
        }
        let generation = epoch / 256;
        let open = generation * 4 + OPEN;
        if self.slots[id].compare_exchange(open, generation * 4 + ENTERED, Ordering::AcqRel, Ordering::Acquire).is_err() {
            return epoch;
        }
        // SAFETY: this helper has entered this generation, so the caller keeps the job alive
        // (and publishes no other) until it signals below, after its last use.
        let job: &Job = unsafe { sync::read(self.job.load(Ordering::Acquire)) };
        let members = (epoch % 256) as usize + 1;
        if catch_unwind(AssertUnwindSafe(|| work(self, id + 1, members, job))).is_err() {
            self.panicked.store(true, Ordering::Release);
        }
        self.done[id].store(generation, Ordering::Release);
        epoch
    }

    /// Wait for an epoch other than `seen`: spin, then park.
    fn wait(&self, seen: u64, parked: &AtomicBool) -> u64 {
        let start = Instant::now();
        let mut spins = 0u32;
        let mut cooled = false;
        loop {
            let e = self.epoch.load(Ordering::Acquire);
            if e != seen {
                return e;
            }
            spins = spins.wrapping_add(1);
            let waited = if spins.is_multiple_of(256) || cooled { start.elapsed() } else { Duration::ZERO };
            if waited > SPIN {
                parked.store(true, Ordering::SeqCst);
                if self.epoch.load(Ordering::SeqCst) == seen {
                    park();
                }
                parked.store(false, Ordering::SeqCst);
            } else if cooled || waited > SPIN_HOT {
                cooled = true;
                yield_now();
            } else {
                spin_loop();
            }
        }
    }

    /// Run `f(0)`, …, `f(tasks − 1)`, each once, over the calling thread and helpers
    /// `0..helpers` (at least one, at most [`Shared::new`]'s count); returns when all have
    /// finished, also when a task on the caller unwinds. `wake` runs once the loop is
    /// published (to unpark parked helpers), `took_over` each time the caller takes a helper's
    /// share because that helper had not entered. Returns whether a task panicked on a helper.
    ///
    /// # Safety
    /// No other call of `run` on this `Shared` runs at the same time.
    pub(super) unsafe fn run(
        &self,
        tasks: usize,
        helpers: usize,
        f: &(dyn Fn(usize) + Sync),
        wake: impl FnOnce(),
        took_over: impl Fn(),
    ) -> bool {
        // SAFETY (lifetime): `Join` below does not return before every helper has finished with
        // the job, so the erased borrow never outlives `f`.
        let erased: &'static Job = unsafe { std::mem::transmute::<&(dyn Fn(usize) + Sync + '_), &'static Job>(f) };
        let held = Held::new(erased);
        self.tasks.store(tasks, Ordering::Release);
        self.panicked.store(false, Ordering::Release);
        self.job.store(held.ptr(), Ordering::Release);
        let generation = self.epoch.load(Ordering::Relaxed) / 256 + 1;
        for slot in &self.slots[..helpers] {
            slot.store(generation * 4 + OPEN, Ordering::Release);
        }
        self.epoch.store(generation * 256 + helpers as u64, Ordering::SeqCst);
        wake();
        {
            let join = Join { s: self, generation, helpers };
            work(self, 0, helpers + 1, f);
            // The tasks of helpers that have not entered by now are the caller's.
            for h in 0..helpers {
                if join.close(h) {
                    took_over();
                    work(self, h + 1, helpers + 1, f);
                }
            }
        }
        drop(held);
        self.panicked.load(Ordering::Acquire)
    }
}

/// Closes a published loop to the helpers that have not entered it and waits for those that
/// have, also when the caller's own tasks unwind (the job must outlive every use).
struct Join<'a> {
    s: &'a Shared,
    generation: u64,
    helpers: usize,
}

impl Join<'_> {
    /// Close helper `h`'s part of the loop if it has not entered: `true` if it is the caller's
    /// to run now.
    fn close(&self, h: usize) -> bool {
        let g = self.generation * 4;
        self.s.slots[h].compare_exchange(g + OPEN, g + CLOSED, Ordering::AcqRel, Ordering::Acquire).is_ok()
    }
}

impl Drop for Join<'_> {
    fn drop(&mut self) {
        for h in 0..self.helpers {
            if !self.close(h) && self.s.slots[h].load(Ordering::Acquire) == self.generation * 4 + ENTERED {
                // Entered: it is running its tasks. Spin, then give the core up between looks
                // (it may share this core with the helper on a crowded machine).
                let mut spins = 0u32;
                while self.s.done[h].load(Ordering::Acquire) != self.generation {
                    spins = spins.saturating_add(1);
                    if spins < 1 << 14 {
                        spin_loop();
                    } else {
                        yield_now();
                    }
                }
            }
        }
        self.s.job.store(std::ptr::null_mut(), Ordering::Release);
    }
}
