//! Where the web console's files come from: a folder on disk, or the copy embedded in the binary
//! at build time (see `server/build.rs`).

use std::path::{Path, PathBuf};

mod generated {
    include!(concat!(env!("OUT_DIR"), "/embedded_web.rs"));
}

/// The site the server serves at `/`.
#[derive(Debug, Clone)]
pub enum WebSource {
    /// Files read from this folder on each request (development: edit, rebuild, reload).
    Dir(PathBuf),
    /// Files compiled into the binary: (path relative to the site root, bytes), sorted by path.
    Embedded(&'static [(&'static str, &'static [u8])]),
}

impl WebSource {
    /// The site embedded in this binary, if it was built with one (`cargo xtask run` builds it so).
    pub fn embedded() -> Option<Self> {
        (!generated::EMBEDDED.is_empty()).then_some(Self::Embedded(generated::EMBEDDED))
    }

    /// A folder, if it holds a site (an `index.html`).
    pub fn dir(path: &Path) -> Option<Self> {
        path.join("index.html")
            .is_file()
            .then(|| Self::Dir(path.to_path_buf()))
    }

    /// Human-readable: where the page comes from.
    pub fn describe(&self) -> String {
        match self {
            Self::Dir(d) => format!("from {}", d.display()),
            Self::Embedded(files) => format!(
                "embedded in the binary ({} files, {:.2} MB)",
                files.len(),
                files.iter().map(|(_, b)| b.len()).sum::<usize>() as f64 / 1e6
            ),
        }
    }

    /// The bytes at `path` (relative, `/`-separated, already checked for `..`), if any.
    pub async fn read(&self, path: &str) -> Option<Vec<u8>> {
        match self {
            Self::Dir(d) => tokio::fs::read(d.join(path)).await.ok(),
            Self::Embedded(files) => lookup(files, path).map(<[u8]>::to_vec),
        }
    }
}

/// Binary search of a sorted embedded table.
fn lookup(files: &'static [(&'static str, &'static [u8])], path: &str) -> Option<&'static [u8]> {
    files
        .binary_search_by(|(p, _)| (*p).cmp(path))
        .ok()
        .map(|i| files[i].1)
}

#[cfg(test)]
mod tests {
    use super::*;

    static SITE: &[(&str, &[u8])] = &[
        ("index.html", b"<html>"),
        ("pkg/a.js", b"js"),
        ("pkg/a_bg.wasm", b"\0asm"),
        ("style.css", b"body{}"),
    ];

    #[test]
    fn embedded_files_are_found_by_path() {
        assert_eq!(lookup(SITE, "index.html"), Some(&b"<html>"[..]));
        assert_eq!(lookup(SITE, "pkg/a_bg.wasm"), Some(&b"\0asm"[..]));
        assert_eq!(lookup(SITE, "pkg"), None);
        assert_eq!(lookup(SITE, "missing.js"), None);
        assert!(WebSource::Embedded(SITE).describe().contains("4 files"));
    }

    #[test]
    fn the_generated_table_is_sorted() {
        // Binary search needs it; the build script sorts it.
        assert!(generated::EMBEDDED.windows(2).all(|w| w[0].0 < w[1].0));
    }
}
