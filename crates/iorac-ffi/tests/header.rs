//! The committed C header `include/iorac.h` is what cbindgen generates from the crate today.
//! `IORAC_UPDATE_HEADER=1 cargo test -p iorac-ffi --test header` rewrites it.

use std::path::Path;

#[test]
fn committed_header_is_current() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"));
    let config = cbindgen::Config::from_file(dir.join("cbindgen.toml")).expect("cbindgen.toml");
    let mut generated = Vec::new();
    cbindgen::Builder::new()
        .with_config(config)
        .with_src(dir.join("src/lib.rs"))
        .generate()
        .expect("cbindgen generates the header")
        .write(&mut generated);
    let path = dir.join("include/iorac.h");
    if std::env::var_os("IORAC_UPDATE_HEADER").is_some() {
        std::fs::write(&path, &generated).expect("write include/iorac.h");
    }
    let committed = std::fs::read(&path).unwrap_or_default();
    assert!(
        committed == generated,
        "include/iorac.h is out of date: run IORAC_UPDATE_HEADER=1 cargo test -p iorac-ffi --test header"
    );
}
