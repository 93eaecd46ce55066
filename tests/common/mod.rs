//! Helpers shared by the integration tests.

use std::path::PathBuf;

/// The files of `tests/data/<dir>` with what each one's error must name, from its first line
/// (`# expect: FIELD`), in file-name order.
pub fn expected_failures(dir: &str) -> Vec<(PathBuf, String)> {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(dir);
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    files
        .into_iter()
        .map(|path| {
            let text = std::fs::read_to_string(&path).unwrap();
            let expect = text
                .lines()
                .next()
                .unwrap_or_default()
                .trim_start_matches("# expect:")
                .trim()
                .to_string();
            (path, expect)
        })
        .collect()
}
