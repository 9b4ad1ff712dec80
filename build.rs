//! Records the commit the binary is built from (`git describe --always --dirty`), so that
//! experiment summaries name the code that produced them rather than the state of whatever
//! working tree they are run in. Without git (a source tarball), it is "unknown".

use std::process::Command;

fn main() {
    let commit = Command::new("git")
        .args(["describe", "--always", "--dirty", "--abbrev=12"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_else(|| "unknown".into());
    println!("cargo:rustc-env=KIRI_COMMIT={commit}");
    // Rebuild when HEAD moves or the index changes (a commit, a checkout, staging).
    println!("cargo:rerun-if-changed=.git/HEAD");
    println!("cargo:rerun-if-changed=.git/index");
    println!("cargo:rerun-if-changed=.git/refs");
    // And when the sources change, so that "-dirty" is not stale.
    println!("cargo:rerun-if-changed=src");
}
