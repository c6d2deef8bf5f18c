//! Bounded reading of model description files: a file larger than a limit (or a stream that
//! never ends, such as `/dev/zero`) is refused after reading at most the limit plus one
//! byte, instead of being read until memory runs out.

use std::io::Read;
use std::path::Path;

/// Largest URDF document read (bytes): 32 MiB, far above any robot description (the largest
/// published ones, with many links and inline geometry, are a few MiB).
pub const MAX_URDF_BYTES: u64 = 32 * 1024 * 1024;

/// Largest TOML model description read (bytes): 8 MiB.
pub const MAX_MODEL_FILE_BYTES: u64 = 8 * 1024 * 1024;

/// Deepest XML element nesting accepted in a URDF document (`<robot>` is level 1). Robot
/// descriptions nest 5 to 8 levels (`robot/link/visual/geometry/mesh`, Gazebo plugins); the
/// limit keeps the recursive XML parser far from overflowing its stack.
pub const MAX_XML_DEPTH: usize = 100;

/// Reads the text file at `path`, refusing more than `limit` bytes. The error is one line
/// in the user's terms (`cannot read the file: ...`, `the file is larger than ... bytes`).
pub fn read_text_file(path: &Path, limit: u64) -> std::result::Result<String, String> {
    let file = std::fs::File::open(path).map_err(|e| format!("cannot read the file: {e}"))?;
    let mut bytes = Vec::new();
    file.take(limit + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| format!("cannot read the file: {e}"))?;
    if bytes.len() as u64 > limit {
        return Err(format!(
            "the file is larger than {limit} bytes ({} MiB), the most a model description may \
             have; is it the right file?",
            limit / (1024 * 1024)
        ));
    }
    String::from_utf8(bytes)
        .map_err(|e| format!("cannot read the file: it is not UTF-8 text ({e})"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_file_over_the_limit_is_refused_and_one_under_is_read() {
        let dir = std::env::temp_dir().join(format!("iorac-input-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("ten.txt");
        std::fs::write(&path, "0123456789").unwrap();
        assert_eq!(read_text_file(&path, 10).unwrap(), "0123456789");
        let e = read_text_file(&path, 9).unwrap_err();
        assert!(e.contains("larger than 9 bytes"), "{e}");
        let e = read_text_file(&dir.join("missing.txt"), 9).unwrap_err();
        assert!(e.starts_with("cannot read the file"), "{e}");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[cfg(unix)]
    #[test]
    fn an_endless_stream_is_refused_after_the_limit() {
        let e = read_text_file(Path::new("/dev/zero"), 1 << 20).unwrap_err();
        assert!(e.contains("larger than 1048576 bytes"), "{e}");
    }
}
