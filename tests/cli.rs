//! The real `kiri` binary on a tiny medium and on bad input.

use std::process::Command;

fn kiri(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_kiri")).args(args).output().expect("kiri runs")
}

fn tmp(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("kiri-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

#[test]
fn sample_free_paths_writes_csv_and_summary() {
    let out = tmp("fp.csv");
    let o = kiri(&[
        "sample-free-paths",
        "--density",
        "constant:2",
        "--majorant",
        "grid-b",
        "--majorant-res",
        "4",
        "-n",
        "500",
        "--seed",
        "3",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let csv = std::fs::read_to_string(&out).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines[0], "distance");
    assert_eq!(lines.len(), 501);
    assert!(lines[1..].iter().all(|l| *l == "inf" || l.parse::<f32>().is_ok_and(|t| t >= 0.0)));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("majorant_violations=0") && err.contains("bytes="), "{err}");
    // Same seed, same file, whatever the thread count.
    let out2 = tmp("fp2.csv");
    let o2 = Command::new(env!("CARGO_BIN_EXE_kiri"))
        .env("RAYON_NUM_THREADS", "1")
        .args(["sample-free-paths", "--density", "constant:2", "--majorant", "grid-b", "--majorant-res", "4"])
        .args(["-n", "500", "--seed", "3", "-o", out2.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o2.status.success());
    assert_eq!(csv, std::fs::read_to_string(&out2).unwrap());
}

#[test]
fn sample_free_paths_reads_a_vol_grid() {
    let vol = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/mitsuba-3x4x5.vol");
    let out = tmp("vol.csv");
    let density = format!("vol:{}", vol.display());
    let o = kiri(&[
        "sample-free-paths",
        "--density",
        &density,
        "--scale",
        "0.01",
        "-n",
        "200",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(std::fs::read_to_string(&out).unwrap().lines().count(), 201);
}

#[test]
fn bad_input_is_a_clear_error_not_a_panic() {
    let cases: &[(&[&str], &str)] = &[
        (&["--density", "constant:-1"], "non-negative"),
        (&["--density", "constant:nan"], "non-negative"),
        (&["--density", "fog"], "--density"),
        (&["--K", "0"], "K must be"),
        (&["--E", "0.5"], "E must be"),
        (&["--noise-res", "0"], "resolution"),
        (&["--majorant", "grid-a", "--majorant-res", "0"], "majorant grid resolution"),
        (&["--majorant", "octree"], "possible values: global, grid-a"),
        (&["--lookup", "cubic"], "possible values: nearest, trilinear"),
        (&["--first-flight", "camera"], "possible values: reciprocal"),
        (&["--model", "gamma3"], "unknown variant `gamma3`"),
        (&["--model", "gamma2:3"], "only davis takes a shape"),
        (&["--model", "davis:0.5"], "davis a > 1"),
        (&["--direction", "0,0,0"], "non-zero"),
        (&["--origin", "1,2"], "three comma-separated"),
        (&["--box-max", "0,1,1"], "positive extent"),
        (&["-n", "0"], "-n must be"),
        (&["--density", "vol:/nonexistent.vol"], "cannot read volume file /nonexistent.vol"),
        (&["--scale=-2"], "--scale"),
    ];
    for (args, needle) in cases {
        let mut all = vec!["sample-free-paths", "--noise-res", "8", "-n", "10", "-o", "/dev/null"];
        all.extend_from_slice(args);
        let o = kiri(&all);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{args:?} should fail");
        assert!(err.contains(needle), "{args:?}: expected '{needle}' in: {err}");
        assert!(!err.contains("panicked"), "{args:?} panicked: {err}");
    }
}

const TINY: &str = r#"
[render]
spp = 4
[camera]
type = "perspective"
origin = [0.0, 0.0, 3.0]
target = [0.0, 0.0, 0.0]
fov = 40.0
width = 8
height = 6
[medium]
box_min = [-0.5, -0.5, -0.5]
box_max = [0.5, 0.5, 0.5]
albedo = 0.8
[medium.density]
type = "noise"
K = 10.0
E = 2.0
res = 8
[light]
type = "constant"
radiance = [1.0, 0.5, 0.25]
"#;

fn scene_file(name: &str, text: &str) -> std::path::PathBuf {
    let p = tmp(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn render_writes_exr_png_and_variance_and_says_where() {
    let scene = scene_file("tiny.toml", TINY);
    let out = tmp("tiny.exr");
    let o = kiri(&["render", scene.to_str().unwrap(), "-o", out.to_str().unwrap(), "--variance", "--quiet"]);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(stdout.contains("tiny.exr") && stdout.contains("tiny.png"), "{stdout}");
    assert!(stdout.contains("paths/s=") && stdout.contains("majorant_violations=0"), "{stdout}");
    for f in ["tiny.exr", "tiny.png", "tiny.variance.exr"] {
        assert!(tmp(f).metadata().unwrap().len() > 0, "{f} missing");
    }
    // Flags override the file.
    let o = kiri(&[
        "render",
        scene.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--spp",
        "2",
        "--res",
        "5x3",
        "--majorant",
        "grid-b",
        "--majorant-res",
        "3",
        "--threads",
        "1",
        "--seed",
        "9",
        "--quiet",
    ]);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(stdout.contains("spp=2 paths=30 "), "{stdout}");
}

#[test]
fn render_bad_input_is_a_clear_error() {
    let vol = tmp("short.vol");
    let grid = kiri::density::VoxelGrid::new([2, 2, 2], vec![1.0; 8]).unwrap();
    kiri::density::write_vol(&vol, &grid, [0.0; 6]).unwrap();
    let bytes = std::fs::read(&vol).unwrap();
    std::fs::write(&vol, &bytes[..bytes.len() - 8]).unwrap();
    let not_exr = tmp("not-an-image.exr");
    std::fs::write(&not_exr, "hello").unwrap();
    let sub = |from: &str, to: &str| TINY.replacen(from, to, 1);
    let density = "type = \"noise\"\nK = 10.0\nE = 2.0\nres = 8";
    let cases: Vec<(String, &str, &[&str])> = vec![
        ("[camera\n".into(), "tiny-bad", &["TOML", "expected"]),
        (sub("albedo = 0.8", "albedo = 0.8\nalbedoo = 1"), "unknown", &["albedoo"]),
        (sub("fov = 40.0\n", ""), "missing", &["fov"]),
        (sub("K = 10.0", "K = 0.0"), "K", &["K must be"]),
        (sub("E = 2.0", "E = 0.5"), "E", &["E must be"]),
        (sub("res = 8", "res = 0"), "zero res", &["resolution"]),
        (sub("res = 8", "res = [100000, 100000, 100000]"), "absurd res", &["resolution"]),
        (sub(density, "type = \"constant\"\nvalue = nan"), "nan", &["non-negative"]),
        (sub(density, "type = \"constant\"\nvalue = -1.0"), "negative", &["non-negative"]),
        (
            sub(density, &format!("type = \"vol\"\npath = \"{}\"", vol.display())),
            "vol size",
            &["size mismatch", "short.vol"],
        ),
        (
            sub(density, "type = \"vol\"\npath = \"/nonexistent.vol\""),
            "vol missing",
            &["cannot read", "/nonexistent.vol"],
        ),
        (sub("target = [0.0, 0.0, 0.0]", "target = [0.0, 0.0, 3.0]"), "camera", &["coincide"]),
        (sub("width = 8", "width = 0"), "width", &["image size"]),
        (sub("albedo = 0.8", "albedo = 1.5"), "albedo", &["albedo"]),
        (
            sub(
                "[light]\ntype = \"constant\"\nradiance = [1.0, 0.5, 0.25]",
                &format!("[light]\ntype = \"envmap\"\npath = \"{}\"", not_exr.display()),
            ),
            "envmap",
            &["not-an-image.exr"],
        ),
        (
            sub(
                "[light]\ntype = \"constant\"\nradiance = [1.0, 0.5, 0.25]",
                "[light]\ntype = \"envmap\"\npath = \"/missing/sky.hdr\"",
            ),
            "envmap missing",
            &["/missing/sky.hdr"],
        ),
        (
            sub(
                "[light]\ntype = \"constant\"\nradiance = [1.0, 0.5, 0.25]",
                "[light]\ntype = \"envmap\"\npath = \"sky.jpg\"",
            ),
            "envmap ext",
            &["sky.jpg"],
        ),
        (sub("[medium]", "[medium.majorant]\nstructure = \"octree\"\n[medium]"), "structure", &["octree"]),
        (
            sub("[medium.density]", "[medium.model]\ntype = \"davis\"\na = 0.5\n[medium.density]"),
            "davis",
            &["davis"],
        ),
        (sub("spp = 4", "spp = 0"), "spp", &["spp"]),
        (sub("[medium.density]", "[medium.phase]\ntype = \"hg\"\ng = 1.0\n[medium.density]"), "hg", &["g"]),
    ];
    for (i, (text, what, needles)) in cases.iter().enumerate() {
        let scene = scene_file(&format!("bad{i}.toml"), text);
        let o = kiri(&["render", scene.to_str().unwrap(), "-o", tmp("bad.exr").to_str().unwrap(), "--quiet"]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{what}: should fail");
        assert!(!err.contains("panicked"), "{what}: panicked: {err}");
        assert!(err.contains(&format!("bad{i}.toml")), "{what}: error must name the file: {err}");
        for n in *needles {
            assert!(err.contains(n), "{what}: expected '{n}' in: {err}");
        }
    }
    let o = kiri(&["render", "/nonexistent/scene.toml"]);
    assert!(!o.status.success() && String::from_utf8_lossy(&o.stderr).contains("/nonexistent/scene.toml"));
}

#[test]
fn envmap_with_bad_texels_warns_and_clamps() {
    // A 2×1 EXR with a negative and a NaN channel.
    let map = tmp("bad-texels.exr");
    kiri::image_io::write_exr(
        &map,
        2,
        1,
        &[glam::Vec3::new(-1.0, 1.0, 1.0), glam::Vec3::new(f32::NAN, 1.0, 1.0)],
    )
    .unwrap();
    let text = TINY.replacen(
        "[light]\ntype = \"constant\"\nradiance = [1.0, 0.5, 0.25]",
        &format!("[light]\ntype = \"envmap\"\npath = \"{}\"", map.display()),
        1,
    );
    let scene = scene_file("warn.toml", &text);
    let o = kiri(&["render", scene.to_str().unwrap(), "-o", tmp("warn.exr").to_str().unwrap(), "--quiet"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("warning") && err.contains("2 texels"), "{err}");
}

/// Help is for users: no subcommand's `--help` (clap takes it from doc comments) may show
/// rustdoc link syntax such as "[`crate::tracking::auto`]" — `kiri render --help` once did, in
/// the `--majorant` values.
#[test]
fn help_is_plain_text_for_every_subcommand() {
    use clap::CommandFactory;
    let subcommands: Vec<String> =
        kiri::cli::Cli::command().get_subcommands().map(|c| c.get_name().to_string()).collect();
    assert!(subcommands.iter().any(|s| s == "render") && subcommands.len() >= 7, "{subcommands:?}");
    let mut invocations: Vec<Vec<String>> = vec![vec!["--help".into()]];
    for sub in &subcommands {
        invocations.push(vec![sub.clone(), "--help".into()]);
        invocations.push(vec![sub.clone(), "-h".into()]);
    }
    for args in invocations {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let o = kiri(&args);
        let help = String::from_utf8_lossy(&o.stdout);
        assert!(o.status.success() && help.contains("Usage: kiri"), "kiri {args:?}: {help}");
        for (n, line) in help.lines().enumerate() {
            assert!(
                !line.contains("[`") && !line.contains("`]"),
                "kiri {}: line {} shows rustdoc syntax: {line}",
                args.join(" "),
                n + 1
            );
        }
    }
}
