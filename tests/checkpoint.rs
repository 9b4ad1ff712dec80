//! Checkpoints, resume, pass ranges and merging through the real `kiri` binary: a render
//! SIGKILLed at five random moments and resumed each time, SIGTERM and SIGINT, partial renders
//! merged in several groupings — each final EXR compared byte for byte with one
//! uninterrupted render — and the refusals (other seed or scene, overlap, gaps, corruption).

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

use kiri::film::file::FilmFile;
use kiri::sampler::Sampler;

/// A scene whose 3000 passes take one and a half to three seconds on two cores, set up in milliseconds
/// (constant light, small grid, explicit structure).
const SCENE: &str = r#"
[render]
spp = 1
seed = 3

[camera]
type = "perspective"
origin = [0.3, 0.4, 3.0]
target = [0.0, 0.0, 0.0]
fov = 35.0
width = 40
height = 30

[medium]
box_min = [-0.5, -0.5, -0.5]
box_max = [0.5, 0.5, 0.5]
albedo = 0.9

[medium.density]
type = "noise"
K = 10.0
E = 2.0
res = 16

[medium.majorant]
structure = "grid-a"
res = 8

[light]
type = "constant"
radiance = [1.0, 0.8, 0.6]
"#;

/// A fresh folder holding the scene file (`spp` passes) for one test.
fn workdir(test: &str, spp: u32) -> (PathBuf, PathBuf) {
    let dir = std::env::temp_dir().join(format!("kiri-checkpoint-{}-{test}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let scene = dir.join("scene.toml");
    std::fs::write(&scene, SCENE.replace("spp = 1\n", &format!("spp = {spp}\n"))).unwrap();
    (dir, scene)
}

fn kiri() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_kiri"));
    c.stdin(Stdio::null());
    c
}

fn run(args: &[&str]) -> Output {
    kiri().args(args).output().expect("kiri runs")
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// `kiri render SCENE -o EXR --checkpoint CK` with a checkpoint every 50 ms, quietly.
fn checkpointed_render<'a>(scene: &'a Path, exr: &'a Path, ck: &'a Path) -> [&'a str; 9] {
    ["render", s(scene), "--quiet", "-o", s(exr), "--checkpoint", s(ck), "--checkpoint-interval", "0.05"]
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// The uninterrupted render every other image must equal, byte for byte.
fn reference(dir: &Path, scene: &Path, extra: &[&str]) -> Vec<u8> {
    let exr = dir.join("reference.exr");
    let o = run(&[&["render", s(scene), "--quiet", "-o", s(&exr)], extra].concat());
    assert!(o.status.success(), "{}", stderr(&o));
    std::fs::read(&exr).unwrap()
}

fn wait_for(path: &Path, child: &mut Child) {
    let start = Instant::now();
    while !path.exists() {
        assert!(child.try_wait().unwrap().is_none(), "kiri ended before writing {}", path.display());
        assert!(start.elapsed() < Duration::from_secs(60), "no checkpoint after 60 s");
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// Passes of the long renders that are stopped and resumed.
const LONG: u32 = 3000;

/// The uninterrupted long render, rendered once for the tests that share it.
fn long_reference() -> &'static [u8] {
    static REFERENCE: std::sync::OnceLock<Vec<u8>> = std::sync::OnceLock::new();
    REFERENCE.get_or_init(|| {
        let (dir, scene) = workdir("long-reference", LONG);
        reference(&dir, &scene, &[])
    })
}

#[test]
fn sigkilled_five_times_and_resumed_equals_one_render() {
    let (dir, scene) = workdir("sigkill", LONG);
    let want = long_reference();
    let (ck, exr) = (dir.join("render.kfilm"), dir.join("render.exr"));
    let args = checkpointed_render(&scene, &exr, &ck);
    let mut random = Sampler::new(2024, 0, 0);
    let mut done = Vec::new();
    for kill in 0..5 {
        let mut cmd = kiri();
        cmd.args(args).stdout(Stdio::null()).stderr(Stdio::null());
        if kill > 0 {
            cmd.arg("--resume");
        }
        let mut child = cmd.spawn().unwrap();
        if kill == 0 {
            wait_for(&ck, &mut child);
        }
        // A moment in [20, 140) ms: during setup, a pass or a checkpoint write.
        std::thread::sleep(Duration::from_secs_f32(0.02 + 0.12 * random.next_f32()));
        child.kill().unwrap();
        let status = child.wait().unwrap();
        assert!(
            status.code().is_none(),
            "kill {kill}: kiri finished before it ({status}); the render is too short"
        );
        let saved =
            FilmFile::read(&ck).unwrap_or_else(|e| panic!("kill {kill}: the checkpoint is unreadable: {e}"));
        assert_eq!(saved.film.passes.start, 0);
        done.push(saved.film.passes.end);
    }
    assert!(
        done.windows(2).all(|w| w[0] <= w[1]) && done[4] > done[0],
        "passes saved at each kill: {done:?}"
    );
    assert!(done[4] < LONG, "{done:?}");
    let o = run(&[&args[..], &["--resume"]].concat());
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains(&format!("resuming {} at pass {}", ck.display(), done[4])), "{}", stderr(&o));
    assert!(std::fs::read(&exr).unwrap() == want, "resumed after kills at passes {done:?}: the EXR differs");
}

/// `--resume-or-start`: one command line for a job's first run and every rerun. The first run
/// (no checkpoint yet, only the temporary file a kill during the first save leaves) starts
/// afresh; it is SIGKILLed after a checkpoint, and the same command resumes it to the image of
/// one uninterrupted render, bit for bit; run once more, it resumes the finished film and
/// writes the same image again.
#[test]
fn resume_or_start_starts_afresh_then_resumes_with_one_command_line() {
    let (dir, scene) = workdir("resume-or-start", LONG);
    let want = long_reference();
    let (ck, exr) = (dir.join("render.kfilm"), dir.join("render.exr"));
    std::fs::write(dir.join(".render.kfilm.tmp"), b"half a checkpoint").unwrap();
    let args = [&checkpointed_render(&scene, &exr, &ck)[..], &["--resume-or-start"]].concat();
    assert!(!ck.exists());
    let mut child = kiri().args(&args).stdout(Stdio::null()).stderr(Stdio::piped()).spawn().unwrap();
    wait_for(&ck, &mut child);
    std::thread::sleep(Duration::from_millis(100));
    child.kill().unwrap();
    let o = child.wait_with_output().unwrap();
    assert!(
        o.status.code().is_none(),
        "kiri finished before the kill ({}); the render is too short",
        o.status
    );
    assert!(stderr(&o).contains("starting afresh"), "{}", stderr(&o));
    let saved = FilmFile::read(&ck).unwrap().film.passes;
    assert!(saved.start == 0 && saved.end > 0 && saved.end < LONG, "{saved:?}");
    let o = run(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains(&format!("resuming {} at pass {}", ck.display(), saved.end)),
        "{}",
        stderr(&o)
    );
    assert!(std::fs::read(&exr).unwrap() == want, "resumed at pass {}: the EXR differs", saved.end);
    std::fs::remove_file(&exr).unwrap();
    let o = run(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains(&format!("at pass {LONG}")), "{}", stderr(&o));
    assert!(std::fs::read(&exr).unwrap() == want, "the rerun of a finished render differs");
}

/// `--resume-or-start` with a short render that no kill interrupts equals one render, and a
/// checkpoint that is there but corrupt, empty or of another render is an error, left in place.
#[test]
fn resume_or_start_finishes_a_first_run_and_never_discards_a_bad_checkpoint() {
    let (dir, scene) = workdir("resume-or-start-refuse", 6);
    let want = reference(&dir, &scene, &[]);
    let (ck, exr) = (dir.join("c.kfilm"), dir.join("c.exr"));
    let args = ["render", s(&scene), "--quiet", "-o", s(&exr), "--checkpoint", s(&ck), "--resume-or-start"];
    let o = run(&args);
    assert!(o.status.success() && stderr(&o).contains("starting afresh"), "{}", stderr(&o));
    assert!(std::fs::read(&exr).unwrap() == want, "the first run differs from one render");
    assert_eq!(FilmFile::read(&ck).unwrap().film.passes, 0..6);
    let o = run(&[&args[..], &["--seed", "4"]].concat());
    assert!(!o.status.success(), "resumed a checkpoint of another seed");
    assert!(stderr(&o).contains("seed: 3 in the checkpoint, 4 in this render"), "{}", stderr(&o));
    let good = std::fs::read(&ck).unwrap();
    let mut flipped = good.clone();
    flipped[good.len() / 2] ^= 0x10;
    for (what, bytes, message) in
        [("flipped", &flipped[..], "checksum mismatch"), ("empty", &[][..], "c.kfilm")]
    {
        std::fs::write(&ck, bytes).unwrap();
        let o = run(&args);
        assert!(!o.status.success(), "{what} checkpoint: the render started afresh");
        assert!(stderr(&o).contains(message), "{what}: {}", stderr(&o));
        assert!(std::fs::read(&ck).unwrap() == bytes, "{what} checkpoint was overwritten");
    }
    // It means nothing without --checkpoint, and --resume already says more.
    let o = run(&["render", s(&scene), "--quiet", "--resume-or-start"]);
    assert!(!o.status.success() && stderr(&o).contains("--checkpoint"), "{}", stderr(&o));
    let o = run(&[&args[..], &["--resume"]].concat());
    assert!(!o.status.success() && stderr(&o).contains("cannot be used with"), "{}", stderr(&o));
}

/// Stops a checkpointed render with `signal` once its first checkpoint exists, checks the
/// status, the images of the passes done and the checkpoint, then resumes it to the end.
fn stopped_by(signal: &str, status: i32) {
    let (dir, scene) = workdir(signal, LONG);
    let want = long_reference();
    let (ck, exr) = (dir.join("render.kfilm"), dir.join("render.exr"));
    let args = checkpointed_render(&scene, &exr, &ck);
    let mut child = kiri().args(args).stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().unwrap();
    wait_for(&ck, &mut child);
    std::thread::sleep(Duration::from_millis(100));
    let sent = Command::new("kill").args([&format!("-{signal}"), &child.id().to_string()]).status().unwrap();
    assert!(sent.success());
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(status), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(err.contains(&format!("stopped by SIG{signal}")) && err.contains("--resume"), "{err}");
    let saved = FilmFile::read(&ck).unwrap();
    let passes = saved.film.passes.clone();
    assert!(passes.start == 0 && passes.end > 0 && passes.end < LONG, "{passes:?}");
    // The EXR written on the signal is the image of the checkpointed passes.
    let partial = kiri::image_io::RgbImage::read(&exr).unwrap();
    assert_eq!(partial.texels, saved.film.means(), "the EXR holds the checkpoint's passes");
    let summary = String::from_utf8_lossy(&o.stdout);
    assert!(summary.contains(&format!("passes=0..{} interrupted", passes.end)), "{summary}");
    let o = run(&[&args[..], &["--resume"]].concat());
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        std::fs::read(&exr).unwrap() == want,
        "resumed after {signal} at pass {}: the EXR differs",
        passes.end
    );
}

#[test]
fn sigterm_leaves_images_and_a_checkpoint_and_exits_143() {
    stopped_by("TERM", 143);
}

#[test]
fn sigint_leaves_images_and_a_checkpoint_and_exits_130() {
    stopped_by("INT", 130);
}

#[test]
fn resume_refuses_another_seed_scene_or_range_and_says_what_differs() {
    let (dir, scene) = workdir("refuse", 6);
    let ck = dir.join("c.kfilm");
    let exr = dir.join("c.exr");
    let base = ["render", s(&scene), "--quiet", "-o", s(&exr), "--checkpoint", s(&ck)];
    let o = run(&[&base[..], &["--spp", "4"]].concat());
    assert!(o.status.success(), "{}", stderr(&o));
    let o = run(&[&base[..], &["--resume", "--seed", "4"]].concat());
    assert!(!o.status.success());
    assert!(stderr(&o).contains("seed: 3 in the checkpoint, 4 in this render"), "{}", stderr(&o));
    let o = run(&[&base[..], &["--resume", "--res", "20x30"]].concat());
    assert!(
        stderr(&o).contains("image size: 40x30 in the checkpoint, 20x30 in this render"),
        "{}",
        stderr(&o)
    );
    let o = run(&[&base[..], &["--resume", "--majorant", "global"]].concat());
    assert!(stderr(&o).contains("majorant: grid-a"), "{}", stderr(&o));
    let o = run(&[&base[..], &["--resume", "--spp", "3"]].concat());
    assert!(stderr(&o).contains("already holds passes 0..4"), "{}", stderr(&o));
    let o = run(&[&base[..], &["--resume", "--passes", "2..6"]].concat());
    assert!(stderr(&o).contains("first pass: 0 in the checkpoint, 2 in this render"), "{}", stderr(&o));
    let o = run(&["render", s(&scene), "--quiet", "--checkpoint", s(&dir.join("no/such/c.kfilm"))]);
    assert!(!o.status.success() && stderr(&o).contains("does not exist"), "{}", stderr(&o));
    let o = run(&["render", s(&scene), "--quiet", "--checkpoint", s(&dir.join("none.kfilm")), "--resume"]);
    assert!(!o.status.success() && stderr(&o).contains("none.kfilm"), "{}", stderr(&o));
    // A corrupted checkpoint is refused, not resumed.
    let mut bytes = std::fs::read(&ck).unwrap();
    let i = bytes.len() / 2;
    bytes[i] ^= 0x10;
    std::fs::write(&ck, &bytes).unwrap();
    let o = run(&[&base[..], &["--resume"]].concat());
    assert!(!o.status.success() && stderr(&o).contains("checksum mismatch"), "{}", stderr(&o));
    // And a good one extends to more passes, equal to one render of them.
    let (dir2, _) = workdir("refuse-ref", 6);
    let want = reference(&dir2, &scene, &[]);
    std::fs::remove_file(&ck).unwrap();
    assert!(run(&[&base[..], &["--spp", "4"]].concat()).status.success());
    assert!(run(&[&base[..], &["--resume"]].concat()).status.success());
    assert!(std::fs::read(&exr).unwrap() == want);
}

/// Renders passes `a..b` of the scene into `dir/p{a}-{b}.kfilm`.
fn part(dir: &Path, scene: &Path, a: u32, b: u32, extra: &[&str]) -> PathBuf {
    let path = dir.join(format!("p{a}-{b}{}.kfilm", extra.join("")));
    let range = format!("{a}..{b}");
    let o =
        run(&[&["render", s(scene), "--quiet", "--passes", &range, "--partial", s(&path)], extra].concat());
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains(&format!("passes {a}..{b}")));
    path
}

fn merge(parts: &[&Path], out: &Path, extra: &[&str]) -> Output {
    let mut args = vec!["merge"];
    args.extend(parts.iter().map(|p| s(p)));
    args.extend(["-o", s(out)]);
    args.extend(extra);
    run(&args)
}

#[test]
fn partial_renders_merged_in_any_grouping_equal_one_render() {
    let (dir, scene) = workdir("merge", 12);
    // 150×70 pixels: 3×2 of the EXR's 64×64 tiles, whose order in the file must not vary.
    let text = std::fs::read_to_string(&scene).unwrap();
    std::fs::write(&scene, text.replace("width = 40\nheight = 30", "width = 150\nheight = 70")).unwrap();
    let want = reference(&dir, &scene, &["--variance"]);
    let want_variance = std::fs::read(dir.join("reference.variance.exr")).unwrap();
    let p = |a, b| part(&dir, &scene, a, b, &[]);
    let (p0_5, p5_12, p0_1, p1_2, p2_5, p0_12) = (p(0, 5), p(5, 12), p(0, 1), p(1, 2), p(2, 5), p(0, 12));
    let out = dir.join("merged.exr");
    let groupings: [&[&Path]; 5] = [
        &[&p0_5, &p5_12],
        &[&p5_12, &p0_5],
        &[&p2_5, &p5_12, &p0_1, &p1_2],
        &[&p5_12, &p1_2, &p2_5, &p0_1],
        &[&p0_12],
    ];
    for parts in groupings {
        let var = dir.join("merged.variance.exr");
        let o = merge(parts, &out, &["--variance", s(&var)]);
        assert!(o.status.success(), "{}", stderr(&o));
        assert!(String::from_utf8_lossy(&o.stdout).contains("passes 0..12, spp=12"));
        assert!(std::fs::read(&out).unwrap() == want, "merge of {parts:?} differs from the render");
        assert!(std::fs::read(&var).unwrap() == want_variance, "variance of {parts:?} differs");
        assert!(dir.join("merged.png").exists());
    }
    // Merging in stages: 0..5 and 5..12 into one film, then alone.
    let staged = dir.join("staged.kfilm");
    let o = merge(&[&p2_5, &p0_1, &p1_2], &out, &["--partial", s(&staged)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = merge(&[&p5_12, &staged], &out, &[]);
    assert!(o.status.success() && std::fs::read(&out).unwrap() == want, "{}", stderr(&o));
}

#[test]
fn merge_refuses_overlaps_gaps_foreign_and_corrupted_parts() {
    let (dir, scene) = workdir("merge-refuse", 8);
    let (p0_4, p4_8, p3_6, p6_8) = (
        part(&dir, &scene, 0, 4, &[]),
        part(&dir, &scene, 4, 8, &[]),
        part(&dir, &scene, 3, 6, &[]),
        part(&dir, &scene, 6, 8, &[]),
    );
    let out = dir.join("m.exr");
    let fails = |parts: &[&Path], extra: &[&str], message: &str| {
        let o = merge(parts, &out, extra);
        assert!(!o.status.success(), "{parts:?} merged");
        assert!(stderr(&o).contains(message), "{parts:?}: {}", stderr(&o));
    };
    fails(&[&p0_4, &p3_6, &p6_8], &[], "overlap: passes 3..4 would be counted twice");
    fails(&[&p0_4, &p6_8], &[], "no part covers passes 4..6");
    fails(&[&p4_8], &[], "no part covers passes 0..4");
    let o = merge(&[&p0_4, &p6_8], &out, &["--allow-gaps"]);
    assert!(
        o.status.success() && String::from_utf8_lossy(&o.stdout).contains("spp=6 (missing 4..6)"),
        "{}",
        stderr(&o)
    );
    fails(&[&p0_4, &p6_8], &["--allow-gaps", "--partial", s(&dir.join("x.kfilm"))], "one unbroken range");
    // Another seed, another scene.
    let seed = part(&dir, &scene, 4, 8, &["--seed", "9"]);
    fails(&[&p0_4, &seed], &[], "seed: 3 in");
    let denser = dir.join("denser.toml");
    std::fs::write(&denser, std::fs::read_to_string(&scene).unwrap().replace("K = 10.0", "K = 10.5"))
        .unwrap();
    let other = part(&dir, &denser, 4, 8, &[]);
    fails(&[&p0_4, &other], &[], "density field:");
    // A flipped byte, a truncated file, something else entirely.
    let bytes = std::fs::read(&p4_8).unwrap();
    let flipped = dir.join("flipped.kfilm");
    let mut b = bytes.clone();
    b[bytes.len() - 100] ^= 1;
    std::fs::write(&flipped, b).unwrap();
    fails(&[&p0_4, &flipped], &[], "flipped.kfilm: checksum mismatch");
    let cut = dir.join("cut.kfilm");
    std::fs::write(&cut, &bytes[..bytes.len() - 7]).unwrap();
    fails(&[&p0_4, &cut], &[], "cut.kfilm: truncated");
    fails(&[&p0_4, &scene], &[], "not a Kiri film file");
}
