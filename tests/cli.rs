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
fn bad_input_is_a_clear_error_not_a_panic() {
    let cases: &[(&[&str], &str)] = &[
        (&["--density", "constant:-1"], "non-negative"),
        (&["--density", "constant:nan"], "non-negative"),
        (&["--density", "fog"], "--density"),
        (&["--K", "0"], "K must be"),
        (&["--E", "0.5"], "E must be"),
        (&["--noise-res", "0"], "resolution"),
        (&["--majorant-res", "0"], "majorant grid resolution"),
        (&["--majorant", "octree"], "unknown majorant structure"),
        (&["--model", "davis:0.5"], "davis a > 1"),
        (&["--direction", "0,0,0"], "non-zero"),
        (&["--origin", "1,2"], "three comma-separated"),
        (&["--box-max", "0,1,1"], "positive extent"),
        (&["-n", "0"], "-n must be"),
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
