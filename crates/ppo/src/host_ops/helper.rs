//! A second thread that spins through a PPO update, so that the actor's and critic's passes
//! of a minibatch run on both cores without waiting for a thread to wake. Handed to rayon, a
//! pass first waits for a sleeping worker: at 64 rows (about 30 µs a pass) that made
//! stable-baselines3's minibatch slower than the two passes one after the other, and at the
//! default 512 rows the default training took 38.5 s with rayon's threads against 28.0 s with
//! the helper (issue 19). Rayon and the other
//! pools we know of park idle threads, so the spinning is written here: it is the update's
//! own scheduling, as the host operations are its own arithmetic.
//!
//! [`during`] runs a closure with the helper spinning beside it; inside it, [`join`] runs one
//! closure here and the other on the helper. Outside it, [`join`] is `rayon::join`. The
//! helper is one thread for the process, started on first use and parked between updates.
//! Which thread runs a closure never changes what it computes, so results do not depend on
//! the helper.
//!
//! The waiting threads spin a little, then yield to the scheduler between checks, so a
//! machine with more runnable threads than cores (other processes) still gets its cores.

use std::cell::{Cell, UnsafeCell};
use std::panic::{AssertUnwindSafe, catch_unwind, resume_unwind};
use std::sync::OnceLock;
use std::sync::atomic::{AtomicBool, AtomicU8, Ordering};
use std::thread::Thread;

/// The helper's states: parked outside a [`during`]; inside one, spinning while IDLE, DONE or
/// PANICKED and running a job once SUBMITTED.
const PARKED: u8 = 0;
const IDLE: u8 = 1;
const SUBMITTED: u8 = 2;
const DONE: u8 = 3;
const PANICKED: u8 = 4;

/// Checks spent in a busy loop before each further check yields the core.
const SPINS_BEFORE_YIELD: u32 = 256;

/// A job erased to a raw pointer; [`join`] keeps what it points to alive until the helper
/// has run it.
type Job = *mut (dyn FnMut() + Send);

/// The process's helper thread and the hand-over to it: one job at a time, from the one
/// thread in a [`during`].
struct Helper {
    state: AtomicU8,
    job: UnsafeCell<Option<Job>>,
    /// Whether a [`during`] has the helper (a second one, on another thread, runs alone).
    taken: AtomicBool,
    thread: Thread,
}

// SAFETY: `job` is written only by the thread in `during` while the state is IDLE, DONE or
// PANICKED, and read only by the helper after it has seen SUBMITTED (release/acquire on
// `state` orders the accesses); the job itself is `Send`.
unsafe impl Sync for Helper {}
// SAFETY: a job pointer in `job` is only run by the helper, which the job's `Send` allows.
unsafe impl Send for Helper {}

thread_local! {
    /// The helper while this thread is in a [`during`] that has it, else null.
    static HELD: Cell<*const Helper> = const { Cell::new(std::ptr::null()) };
}

/// The helper thread, started on first use; `None` if the thread cannot be started.
fn helper() -> Option<&'static Helper> {
    static HELPER: OnceLock<Option<Helper>> = OnceLock::new();
    let started = HELPER.get_or_init(|| {
        let thread = std::thread::Builder::new()
            .name("ppo-update-helper".into())
            .spawn(|| {
                loop {
                    match HELPER.get() {
                        Some(Some(helper)) => helper.serve(),
                        _ => std::thread::park(),
                    }
                }
            })
            .ok()?
            .thread()
            .clone();
        Some(Helper {
            state: AtomicU8::new(PARKED),
            job: UnsafeCell::new(None),
            taken: AtomicBool::new(false),
            thread,
        })
    });
    started.as_ref()
}

/// Waits until `ready` holds, spinning, then yielding between checks.
fn wait_until(mut ready: impl FnMut() -> bool) {
    let mut checks = 0u32;
    while !ready() {
        if checks < SPINS_BEFORE_YIELD {
            checks += 1;
            std::hint::spin_loop();
        } else {
            std::thread::yield_now();
        }
    }
}

impl Helper {
    /// The helper thread's loop: parked outside a [`during`], inside one running each
    /// submitted job.
    fn serve(&self) -> ! {
        loop {
            let mut state = PARKED;
            wait_until(|| {
                state = self.state.load(Ordering::Acquire);
                state == SUBMITTED || state == PARKED
            });
            if state == PARKED {
                std::thread::park(); // woken by `during` (or spuriously: then checks again)
                continue;
            }
            // SAFETY: SUBMITTED was stored after the job (see `Helper`'s Sync).
            let job = unsafe { (*self.job.get()).take() }.expect("a submitted job");
            // SAFETY: the submitter waits for DONE or PANICKED before the job's borrows end.
            let ran = catch_unwind(AssertUnwindSafe(|| unsafe { (*job)() }));
            let done = if ran.is_ok() { DONE } else { PANICKED };
            self.state.store(done, Ordering::Release);
        }
    }
}

/// Parks the helper and gives it back when [`during`]'s closure returns or unwinds.
struct Release(&'static Helper);

impl Drop for Release {
    fn drop(&mut self) {
        HELD.with(|h| h.set(std::ptr::null()));
        self.0.state.store(PARKED, Ordering::Release);
        self.0.taken.store(false, Ordering::Release);
    }
}

/// Runs `f` with the helper thread spinning beside it for [`join`], when the rayon pool has
/// at least two threads (`RAYON_NUM_THREADS=1`, as `cli hpo`'s worker processes on two cores
/// set it, runs `f` alone) and no other thread's `during` has the helper; inside another
/// `during`, runs `f` in that one's.
pub fn during<R>(f: impl FnOnce() -> R) -> R {
    if active() || rayon::current_num_threads() < 2 {
        return f();
    }
    let Some(helper) = helper() else {
        return f();
    };
    if helper.taken.swap(true, Ordering::Acquire) {
        return f();
    }
    let _release = Release(helper);
    helper.state.store(IDLE, Ordering::Release);
    helper.thread.unpark();
    HELD.with(|h| h.set(helper));
    f()
}

/// Whether this thread is inside [`during`] with a helper to [`join`] on.
pub fn active() -> bool {
    HELD.with(|h| !h.get().is_null())
}

/// Runs `a` on this thread and `b` on the helper of the [`during`] this thread is in (on
/// rayon's pool outside one; both here when the helper is busy with an enclosing `join`'s),
/// and returns both results; a panic in either is resumed here once both have finished.
pub fn join<RA: Send, RB: Send>(
    a: impl FnOnce() -> RA + Send,
    b: impl FnOnce() -> RB + Send,
) -> (RA, RB) {
    let held = HELD.with(Cell::get);
    if held.is_null() {
        return rayon::join(a, b);
    }
    // SAFETY: a non-null `HELD` is the `'static` helper.
    let helper: &Helper = unsafe { &*held };
    // A `join` inside the first closure of another finds the helper busy: both run here.
    if helper.state.load(Ordering::Acquire) == SUBMITTED {
        return (a(), b());
    }
    let (mut b, mut rb) = (Some(b), None);
    let mut task = || rb = Some((b.take().expect("run once"))());
    let task: &mut (dyn FnMut() + Send + '_) = &mut task;
    // SAFETY: only the lifetime is erased; this function waits below until the helper has
    // finished with the job, even when `a` panics, so the borrows outlive its use.
    let job: Job = unsafe { std::mem::transmute(task) };
    // SAFETY: the helper is IDLE, DONE or PANICKED: the helper does not read `job` now.
    unsafe { *helper.job.get() = Some(job) };
    helper.state.store(SUBMITTED, Ordering::Release);
    let ra = catch_unwind(AssertUnwindSafe(a));
    let mut state = SUBMITTED;
    wait_until(|| {
        state = helper.state.load(Ordering::Acquire);
        state == DONE || state == PANICKED
    });
    match (ra, state) {
        (Err(panic), _) => resume_unwind(panic),
        (Ok(_), PANICKED) => panic!("a job on the update's helper thread panicked"),
        (Ok(ra), _) => (ra, rb.expect("the helper ran the job")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::{Duration, Instant};

    /// Runs `f` inside a [`during`] that has the helper, waiting while other tests of this
    /// binary (which run in parallel) hold it; `None` on a one-thread rayon pool.
    fn with_helper<R>(f: impl Fn() -> R) -> Option<R> {
        if rayon::current_num_threads() < 2 {
            return None;
        }
        let start = Instant::now();
        loop {
            if let Some(r) = during(|| active().then(&f)) {
                return Some(r);
            }
            assert!(
                start.elapsed() < Duration::from_secs(60),
                "never got the helper"
            );
            std::thread::sleep(Duration::from_millis(1));
        }
    }

    #[test]
    fn join_runs_the_second_closure_on_the_helper_inside_during() {
        let here = std::thread::current().id();
        let id = || std::thread::current().id();
        if let Some((a, b)) = with_helper(|| join(id, id)) {
            assert_eq!(a, here);
            assert_ne!(b, here, "the second closure ran on the calling thread");
        }
        assert!(!active(), "the helper outlived `during`");
        // Outside `during`, `join` is rayon's, and gives the same results.
        assert_eq!(join(|| 1, || 2), (1, 2));
    }

    #[test]
    fn many_joins_return_each_result_in_order() {
        let sums = with_helper(|| -> Vec<(u64, u64)> {
            (0..2000u64)
                .map(|k| join(|| (0..k).sum(), || (0..k).map(|i| i * i).sum()))
                .collect()
        });
        for (k, (s, q)) in sums.into_iter().flatten().enumerate() {
            let k = k as u64;
            assert_eq!(s, (0..k).sum::<u64>());
            assert_eq!(q, (0..k).map(|i| i * i).sum::<u64>());
        }
    }

    #[test]
    fn a_join_inside_a_join_runs_here_while_the_helper_is_busy() {
        let nested = with_helper(|| {
            join(
                || join(|| 1, || 2),
                || {
                    std::thread::sleep(Duration::from_millis(5));
                    3
                },
            )
        });
        if let Some(result) = nested {
            assert_eq!(result, ((1, 2), 3));
        }
    }

    #[test]
    fn a_panic_on_the_helper_reaches_the_caller_and_the_helper_goes_on() {
        with_helper(|| {
            let failed = catch_unwind(|| join(|| 1, || -> i32 { panic!("on the helper") }));
            assert!(failed.is_err());
            assert_eq!(join(|| 2, || 3), (2, 3));
        });
    }
}
