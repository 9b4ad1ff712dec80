//! The fuzz campaign's runner: mutated inputs of every target, each run in `catch_unwind`
//! under a largest-allocation watch, on worker threads a watchdog times.
//!
//! A [`Target`] is a parser (or parse-and-build chain) with its valid seed inputs and what the
//! mutator knows of their structure; adding a parser to the campaign is one more `Target` in
//! the list `tests/fuzz.rs` hands to [`run_campaign`]. Input `i` of a target is a pure function
//! of (campaign seed, target name, i), so every finding is reproduced by its index alone, and
//! its bytes are also written under `target/tmp/fuzz-findings/`.
//!
//! What fails an input: a panic that escapes the target (its message and location are kept by a
//! panic hook that only listens on fuzz threads); a single allocation above the target's limit
//! (a size field believed before it was checked against the file); running longer than the
//! time budget (a hang: the watchdog stops the campaign and reports it); or an error message
//! that does not name the input file (a rejection must say which file is wrong).

use std::cell::RefCell;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, Once};
use std::time::{Duration, Instant};

use super::alloc::{HARD_CAP, set_oversize_hook, set_unwatched_oversize_hook, watch_largest};
use super::mutate::{Shape, mutate, rng_for};

/// What a target made of one input.
pub enum Outcome {
    /// Parsed (and built) into a valid result.
    Valid,
    /// Rejected with this error message.
    Rejected(String),
    /// Valid as far as read, but it asks for more memory than a campaign input may use (a
    /// procedural or majorant grid the file explicitly requests, within Kiri's limits): not
    /// built.
    Skipped,
}

/// Where a target writes its input when the parser under test reads files.
pub struct Scratch {
    /// A folder holding the targets' companion files (a scene's `.vol`, its environment map).
    pub dir: PathBuf,
    /// This worker's number, so that concurrent workers write different files.
    pub worker: usize,
}

impl Scratch {
    /// A path for this worker's input, ending in `.ext`, beside the companion files.
    pub fn input_path(&self, ext: &str) -> PathBuf {
        self.dir.join(format!("input-{}.{ext}", self.worker))
    }

    /// Writes `bytes` to [`input_path`](Self::input_path) and returns the path.
    pub fn write_input(&self, ext: &str, bytes: &[u8]) -> PathBuf {
        let path = self.input_path(ext);
        std::fs::write(&path, bytes).expect("the scratch folder is writable");
        path
    }
}

/// One parser under fuzz.
pub struct Target {
    /// Short name, used in the counts and in reproducer file names.
    pub name: &'static str,
    /// Valid inputs the mutations start from.
    pub seeds: Vec<Vec<u8>>,
    /// What the mutator knows of the seeds' structure.
    pub shape: Shape,
    /// How many mutated inputs to run (the seeds themselves run first, unmutated).
    pub inputs: u64,
    /// Reads one input. Rejection messages must contain `names`.
    pub run: fn(&[u8], &Scratch) -> Outcome,
    /// What every rejection message must mention (the input's file name).
    pub names: &'static str,
    /// Repairs a mutated input's integrity fields (a length, a checksum) so that most inputs
    /// get past the integrity check into the parser behind it; a tenth are left unrepaired so
    /// the check itself is fuzzed too.
    pub fixup: Option<fn(&mut Vec<u8>)>,
}

impl Target {
    /// A target whose rejections must name the scratch input file (`input-N.ext`) and whose
    /// inputs need no repair.
    pub fn new(
        name: &'static str,
        seeds: Vec<Vec<u8>>,
        shape: Shape,
        inputs: u64,
        run: fn(&[u8], &Scratch) -> Outcome,
    ) -> Self {
        Self { name, seeds, shape, inputs, run, names: "input-", fixup: None }
    }

    /// Input `index`: seeds first, then mutations of a seed chosen by the input's generator.
    pub fn input(&self, campaign_seed: u64, index: u64) -> Vec<u8> {
        if let Some(seed) = self.seeds.get(index as usize) {
            return seed.clone();
        }
        let mut rng = rng_for(campaign_seed, self.name, index);
        use rand::RngExt;
        let seed = &self.seeds[rng.random_range(0..self.seeds.len())];
        let mut input = mutate(seed, &self.shape, &mut rng);
        if let Some(fixup) = self.fixup
            && rng.random_bool(0.9)
        {
            fixup(&mut input);
        }
        input
    }

    fn total(&self) -> u64 {
        self.seeds.len() as u64 + self.inputs
    }

    /// The largest single allocation an input of `len` bytes may make: 64 MiB, plus 64 bytes
    /// per input byte (decoded images and grids are a small multiple of the file).
    pub fn allocation_limit(len: usize) -> usize {
        (64 << 20) + 64 * len
    }
}

/// Counts of one target's inputs.
#[derive(Clone, Debug, Default)]
pub struct Counts {
    /// Inputs run.
    pub inputs: u64,
    /// Valid results.
    pub valid: u64,
    /// Clear rejections.
    pub rejected: u64,
    /// Explicit requests too large to build in the campaign ([`Outcome::Skipped`]).
    pub skipped: u64,
    /// Panics inside a dependency that the library caught and turned into an error (counted,
    /// not failures: `RgbImage::decode` guards its decoders this way on purpose).
    pub contained_panics: u64,
    /// Largest single allocation seen, bytes.
    pub largest_allocation: usize,
}

/// A failed input.
#[derive(Debug)]
pub struct Finding {
    /// Target name.
    pub target: &'static str,
    /// Input index (reproduce with [`Target::input`]).
    pub index: u64,
    /// What went wrong.
    pub problem: String,
    /// Where its bytes were written.
    pub file: PathBuf,
}

/// What a campaign did.
pub struct Report {
    /// Per target, in the order given.
    pub counts: Vec<(&'static str, Counts)>,
    /// Failed inputs (the campaign goes on after a panic or an oversized allocation, and stops
    /// at a hang).
    pub findings: Vec<Finding>,
    /// Wall time.
    pub seconds: f64,
}

thread_local! {
    /// On a fuzz worker: the last panic's message and location since the slot was cleared.
    static PANIC: RefCell<Option<String>> = const { RefCell::new(None) };
    static ON_FUZZ_THREAD: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
    /// The input being run on this thread and where to save it, for the oversize hook.
    static CURRENT: RefCell<(Vec<u8>, PathBuf)> = RefCell::new((Vec::new(), PathBuf::new()));
}

/// Runs `f` on `input` as the campaign does, except for `catch_unwind`: the largest allocation
/// is watched (and one above the hard cap refused and reported with a backtrace).
pub fn run_one<R>(input: Vec<u8>, file: PathBuf, f: impl FnOnce(&[u8]) -> R) -> (R, usize) {
    set_oversize_hook(save_current_on_oversize);
    set_in_flight(Some((file.clone(), input.clone())));
    CURRENT.with(|c| *c.borrow_mut() = (input, file));
    let result = CURRENT.with(|c| {
        let current = c.borrow();
        watch_largest(|| f(&current.0))
    });
    set_in_flight(None);
    result
}

/// Installs (once) a panic hook that records panics on fuzz threads silently and leaves every
/// other thread to the previous hook.
fn install_panic_hook() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if ON_FUZZ_THREAD.with(std::cell::Cell::get) {
                let message = info
                    .payload()
                    .downcast_ref::<&str>()
                    .map(|s| s.to_string())
                    .or_else(|| info.payload().downcast_ref::<String>().cloned())
                    .unwrap_or_else(|| "(non-string payload)".into());
                let location = info.location().map(|l| l.to_string()).unwrap_or_default();
                PANIC.with(|p| *p.borrow_mut() = Some(format!("{message} at {location}")));
            } else {
                previous(info);
            }
        }));
    });
}

/// Saves the running input before the allocator refuses a request above its hard cap (a
/// plain `Vec` then aborts the process: the file is what is left to reproduce it).
pub fn save_current_on_oversize(size: usize) {
    CURRENT.with(|c| {
        let (input, file) = &*c.borrow();
        let saved = match std::fs::write(file, input) {
            Ok(()) => format!("input saved to {}", file.display()),
            Err(e) => format!("cannot save the input to {}: {e}", file.display()),
        };
        let trace = std::backtrace::Backtrace::force_capture();
        eprintln!("fuzz: a request for {size} bytes (above {HARD_CAP}) refused; {saved}; made at\n{trace}");
    });
}

/// Every fuzz thread's input in flight, with where to save it: a request above the hard cap on
/// a helper thread (a rayon pool the target handed work to) cannot tell whose it is.
static IN_FLIGHT: Mutex<Vec<(std::thread::ThreadId, PathBuf, Vec<u8>)>> = Mutex::new(Vec::new());
/// `IN_FLIGHT`'s length, readable without the lock.
static IN_FLIGHT_COUNT: AtomicU64 = AtomicU64::new(0);

fn in_flight() -> std::sync::MutexGuard<'static, Vec<(std::thread::ThreadId, PathBuf, Vec<u8>)>> {
    IN_FLIGHT.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// Records (`Some`) or clears this thread's input in flight.
fn set_in_flight(input: Option<(PathBuf, Vec<u8>)>) {
    static HOOK: Once = Once::new();
    HOOK.call_once(|| set_unwatched_oversize_hook(save_in_flight_on_oversize));
    let me = std::thread::current().id();
    let mut all = in_flight();
    all.retain(|(id, _, _)| *id != me);
    if let Some((file, bytes)) = input {
        all.push((me, file, bytes));
    }
    IN_FLIGHT_COUNT.store(all.len() as u64, Ordering::SeqCst);
}

/// Refuses (true) a helper thread's request above the cap while fuzz inputs are in flight,
/// after saving them all.
fn save_in_flight_on_oversize(size: usize) -> bool {
    if IN_FLIGHT_COUNT.load(Ordering::SeqCst) == 0 {
        return false;
    }
    let Ok(inputs) = IN_FLIGHT.try_lock() else { return true };
    let trace = std::backtrace::Backtrace::force_capture();
    eprintln!(
        "fuzz: a request for {size} bytes (above {HARD_CAP}) on a helper thread refused; made at\n{trace}"
    );
    for (_, file, input) in inputs.iter() {
        let _ = std::fs::write(file, input);
        eprintln!("fuzz: in flight then: {}", file.display());
    }
    true
}

/// Writes a failing input and describes it.
fn record(dir: &Path, target: &'static str, index: u64, input: &[u8], problem: String) -> Finding {
    let file = dir.join(format!("{target}-{index}.bin"));
    let _ = std::fs::create_dir_all(dir);
    let _ = std::fs::write(&file, input);
    Finding { target, index, problem, file }
}

/// The first bytes of `input` in hex, for the failure message.
pub fn hex_head(input: &[u8]) -> String {
    let head: String = input.iter().take(96).map(|b| format!("{b:02x}")).collect();
    if input.len() > 96 { format!("{head}… ({} bytes)", input.len()) } else { head }
}

/// A worker's state as the watchdog sees it.
struct Slot {
    /// Milliseconds since the campaign started at which the running input started, or
    /// `u64::MAX` when idle.
    started_ms: AtomicU64,
    /// (target, index) of the running input.
    running: Mutex<(usize, u64)>,
}

/// Runs every target's inputs on `workers` threads; each input within `budget`.
pub fn run_campaign(
    targets: Vec<Target>,
    campaign_seed: u64,
    scratch_dir: &Path,
    findings_dir: &Path,
    workers: usize,
    budget: Duration,
) -> Report {
    install_panic_hook();
    std::fs::create_dir_all(findings_dir).expect("the findings folder can be created");
    let targets = Arc::new(targets);
    let start = Instant::now();
    let next: Arc<Vec<AtomicU64>> = Arc::new(targets.iter().map(|_| AtomicU64::new(0)).collect());
    let stop = Arc::new(AtomicBool::new(false));
    let results = Arc::new(Mutex::new((
        targets.iter().map(|t| (t.name, Counts::default())).collect::<Vec<_>>(),
        Vec::<Finding>::new(),
    )));
    let slots: Vec<Arc<Slot>> = (0..workers)
        .map(|_| Arc::new(Slot { started_ms: AtomicU64::new(u64::MAX), running: Mutex::new((0, 0)) }))
        .collect();

    let handles: Vec<_> = (0..workers)
        .map(|worker| {
            let (targets, next, stop, results, slot) =
                (targets.clone(), next.clone(), stop.clone(), results.clone(), slots[worker].clone());
            let scratch = Scratch { dir: scratch_dir.to_owned(), worker };
            let findings_dir = findings_dir.to_owned();
            std::thread::Builder::new()
                .name(format!("fuzz-{worker}"))
                .spawn(move || {
                    ON_FUZZ_THREAD.with(|f| f.set(true));
                    set_oversize_hook(save_current_on_oversize);
                    for (t, target) in targets.iter().enumerate() {
                        let mut local = Counts::default();
                        let mut found = Vec::new();
                        loop {
                            let index = next[t].fetch_add(1, Ordering::Relaxed);
                            if index >= target.total() || stop.load(Ordering::Relaxed) {
                                break;
                            }
                            let input = target.input(campaign_seed, index);
                            let file = findings_dir.join(format!("{}-{index}.bin", target.name));
                            set_in_flight(Some((file.clone(), input.clone())));
                            CURRENT.with(|c| *c.borrow_mut() = (input, file));
                            *slot.running.lock().unwrap() = (t, index);
                            slot.started_ms.store(start.elapsed().as_millis() as u64, Ordering::SeqCst);
                            PANIC.with(|p| p.borrow_mut().take());
                            let (result, largest) = CURRENT.with(|c| {
                                let current = c.borrow();
                                watch_largest(|| {
                                    catch_unwind(AssertUnwindSafe(|| (target.run)(&current.0, &scratch)))
                                })
                            });
                            slot.started_ms.store(u64::MAX, Ordering::SeqCst);
                            set_in_flight(None);
                            let input = CURRENT.with(|c| std::mem::take(&mut c.borrow_mut().0));
                            let panic = PANIC.with(|p| p.borrow_mut().take());
                            local.inputs += 1;
                            local.largest_allocation = local.largest_allocation.max(largest);
                            let mut problems = Vec::new();
                            match result {
                                Err(_) => problems.push(format!(
                                    "panicked: {}",
                                    panic.clone().unwrap_or_else(|| "(no message)".into())
                                )),
                                Ok(outcome) => {
                                    if panic.is_some() {
                                        local.contained_panics += 1;
                                    }
                                    match outcome {
                                        Outcome::Valid => local.valid += 1,
                                        Outcome::Skipped => local.skipped += 1,
                                        Outcome::Rejected(message) => {
                                            local.rejected += 1;
                                            if !message.contains(target.names) {
                                                problems.push(format!(
                                                    "rejected without naming {}: {message}",
                                                    target.names
                                                ));
                                            }
                                        }
                                    }
                                }
                            }
                            let limit = Target::allocation_limit(input.len());
                            if largest > limit {
                                problems.push(format!(
                                    "allocated {largest} bytes at once from a {}-byte input (limit {limit})",
                                    input.len()
                                ));
                            }
                            for problem in problems {
                                found.push(record(&findings_dir, target.name, index, &input, problem));
                            }
                        }
                        let mut r = results.lock().unwrap();
                        let c = &mut r.0[t].1;
                        c.inputs += local.inputs;
                        c.valid += local.valid;
                        c.rejected += local.rejected;
                        c.skipped += local.skipped;
                        c.contained_panics += local.contained_panics;
                        c.largest_allocation = c.largest_allocation.max(local.largest_allocation);
                        r.1.extend(found);
                    }
                })
                .expect("spawn a fuzz worker")
        })
        .collect();

    // The watchdog: an input running past the budget is a hang. The campaign stops, the input
    // is reported; its worker cannot be killed and is left behind (the test fails anyway).
    let mut hang = None;
    while !handles.iter().all(|h| h.is_finished()) {
        std::thread::sleep(Duration::from_millis(50));
        let now = start.elapsed().as_millis() as u64;
        for slot in &slots {
            let started = slot.started_ms.load(Ordering::SeqCst);
            if started != u64::MAX && now.saturating_sub(started) > budget.as_millis() as u64 {
                let (t, index) = *slot.running.lock().unwrap();
                hang = Some((t, index, now - started));
            }
        }
        if hang.is_some() {
            stop.store(true, Ordering::Relaxed);
            break;
        }
    }
    let mut findings = Vec::new();
    if let Some((t, index, ms)) = hang {
        let target = &targets[t];
        let input = target.input(campaign_seed, index);
        findings.push(record(
            findings_dir,
            target.name,
            index,
            &input,
            format!(
                "still running after {:.1} s (budget {:.1} s): a hang",
                ms as f64 / 1e3,
                budget.as_secs_f64()
            ),
        ));
    } else {
        for h in handles {
            h.join().expect("fuzz workers catch their inputs' panics");
        }
    }
    let seconds = start.elapsed().as_secs_f64();
    let mut r = results.lock().unwrap();
    findings.append(&mut r.1);
    Report { counts: r.0.clone(), findings, seconds }
}
