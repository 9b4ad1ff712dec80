//! The test binary's global allocator: the system allocator, plus two per-thread observers
//! (per thread, so the tests running in parallel in this one binary do not see each other's
//! allocations).
//!
//! - A count of allocations, always on ([`allocations`]): `hot_path` asserts it does not move.
//! - While [`watch_largest`] runs a closure on the thread, the largest single request it made.
//!   The fuzz campaign uses it to catch a parser that believes a size field before checking it
//!   against the file. A request above [`HARD_CAP`] is not passed on at all: it gets a null
//!   pointer (the `try_reserve` answer; a plain `Vec` aborts the process on it), after the
//!   thread's [`set_oversize_hook`] has saved whatever reproduces it — better than letting a
//!   corrupt header take the machine's memory.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};

/// Requests above this size, while watched, are refused (null) instead of attempted.
pub const HARD_CAP: usize = 1 << 30;

struct CountingAlloc;

thread_local! {
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
    /// The largest request since `watch_largest` began, or `None` when not watching.
    static LARGEST: Cell<Option<usize>> = const { Cell::new(None) };
    static OVERSIZE_HOOK: Cell<Option<fn(usize)>> = const { Cell::new(None) };
}

/// While set (a `fn(usize) -> bool` as usize, 0 = unset), it is asked about requests above
/// [`HARD_CAP`] on threads that are not watched — the worker pools a watched thread hands work
/// to — and they are refused if it says so: the fuzz campaign then saves every input in flight.
static UNWATCHED_OVERSIZE_HOOK: AtomicUsize = AtomicUsize::new(0);

/// Records a request of `size` bytes; false if it must be refused.
fn observe(size: usize) -> bool {
    let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
    let Ok(Some(largest)) = LARGEST.try_with(Cell::get) else {
        return size <= HARD_CAP || !unwatched_oversize(size);
    };
    LARGEST.with(|l| l.set(Some(largest.max(size))));
    if size <= HARD_CAP {
        return true;
    }
    // Stop watching while the hook runs: it may allocate (a file name, a message).
    LARGEST.with(|l| l.set(None));
    if let Some(hook) = OVERSIZE_HOOK.with(Cell::get) {
        hook(size);
    }
    LARGEST.with(|l| l.set(Some(largest.max(size))));
    false
}

// SAFETY: forwards every call to the system allocator unchanged, or returns null (which the
// GlobalAlloc contract allows for any request); the observers touch only thread-locals.
unsafe impl GlobalAlloc for CountingAlloc {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if !observe(layout.size()) {
            return std::ptr::null_mut();
        }
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        if !observe(layout.size()) {
            return std::ptr::null_mut();
        }
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if !observe(new_size) {
            return std::ptr::null_mut();
        }
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
}

/// Asks the process-wide hook about a request above the cap on an unwatched thread; true if
/// it is to be refused.
fn unwatched_oversize(size: usize) -> bool {
    let hook = UNWATCHED_OVERSIZE_HOOK.load(Ordering::SeqCst);
    if hook == 0 {
        return false;
    }
    // SAFETY: the only values stored are 0 and `fn(usize) -> bool` pointers
    // (set_unwatched_oversize_hook).
    let f = unsafe { std::mem::transmute::<usize, fn(usize) -> bool>(hook) };
    f(size)
}

#[global_allocator]
static GLOBAL: CountingAlloc = CountingAlloc;

/// Allocations (including reallocations) this thread has made so far.
pub fn allocations() -> u64 {
    ALLOCATIONS.with(Cell::get)
}

/// Runs `f` and returns its result with the largest single allocation request (bytes) it made
/// on this thread (threads it hands work to are not watched).
pub fn watch_largest<R>(f: impl FnOnce() -> R) -> (R, usize) {
    struct Stop;
    impl Drop for Stop {
        fn drop(&mut self) {
            LARGEST.with(|l| l.set(None));
        }
    }
    LARGEST.with(|l| l.set(Some(0)));
    let stop = Stop;
    let result = f();
    let largest = LARGEST.with(Cell::get).unwrap_or(0);
    drop(stop);
    (result, largest)
}

/// Sets the function this thread calls (unwatched) just before refusing a request above
/// [`HARD_CAP`], with the request's size.
pub fn set_oversize_hook(hook: fn(usize)) {
    OVERSIZE_HOOK.with(|h| h.set(Some(hook)));
}

/// Sets the process-wide hook asked about requests above [`HARD_CAP`] on threads that are not
/// watched; such a request is refused when it returns true.
pub fn set_unwatched_oversize_hook(hook: fn(usize) -> bool) {
    UNWATCHED_OVERSIZE_HOOK.store(hook as usize, Ordering::SeqCst);
}
