//! Lets `cargo test` run this crate's tests: they link libpython (a Python build links nothing,
//! as an extension module), so the test binaries need its folder on their runtime path.
fn main() {
    pyo3_build_config::add_libpython_rpath_link_args();
}
