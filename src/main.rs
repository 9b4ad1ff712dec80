//! The `kiri` command-line program; everything lives in [`kiri::cli`].

fn main() -> std::process::ExitCode {
    kiri::cli::run()
}
