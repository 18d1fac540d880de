//! Where the web console's files come from: a folder on disk, or the copy embedded in the binary
//! at build time (see `server/build.rs`).

use std::borrow::Cow;
use std::path::{Path, PathBuf};

mod generated {
    include!(concat!(env!("OUT_DIR"), "/embedded_web.rs"));
}

/// One embedded file: (path relative to the site root, bytes, gzipped bytes if worth it).
pub type EmbeddedFile = (&'static str, &'static [u8], Option<&'static [u8]>);

/// A file to send: its bytes and whether they are gzipped (`Content-Encoding: gzip`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct WebFile {
    /// The body.
    pub bytes: Cow<'static, [u8]>,
    /// `true` when `bytes` are the gzipped file.
    pub gzip: bool,
}

/// The site the server serves at `/`.
#[derive(Debug, Clone)]
pub enum WebSource {
    /// Files read from this folder on each request (development: edit, rebuild, reload).
    Dir(PathBuf),
    /// Files compiled into the binary: (path relative to the site root, bytes, the bytes
    /// gzipped where that pays), sorted by path.
    Embedded(&'static [EmbeddedFile]),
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
                files.iter().map(|(_, b, _)| b.len()).sum::<usize>() as f64 / 1e6
            ),
        }
    }

    /// The file at `path` (relative, `/`-separated, already checked for `..`), if any: gzipped
    /// when the client accepts gzip and the embedded table has it so.
    pub async fn read(&self, path: &str, accept_gzip: bool) -> Option<WebFile> {
        match self {
            Self::Dir(d) => tokio::fs::read(d.join(path)).await.ok().map(|b| WebFile {
                bytes: Cow::Owned(b),
                gzip: false,
            }),
            Self::Embedded(files) => lookup(files, path, accept_gzip),
        }
    }
}

/// Binary search of a sorted embedded table.
fn lookup(files: &'static [EmbeddedFile], path: &str, accept_gzip: bool) -> Option<WebFile> {
    let i = files.binary_search_by(|(p, _, _)| (*p).cmp(path)).ok()?;
    let (_, raw, gz) = files[i];
    Some(match gz.filter(|_| accept_gzip) {
        Some(gz) => WebFile {
            bytes: Cow::Borrowed(gz),
            gzip: true,
        },
        None => WebFile {
            bytes: Cow::Borrowed(raw),
            gzip: false,
        },
    })
}

/// Whether an `Accept-Encoding` header value accepts gzip (and does not refuse it with `q=0`).
pub fn accepts_gzip(accept_encoding: &str) -> bool {
    accept_encoding.split(',').any(|part| {
        let mut it = part.split(';').map(str::trim);
        let coding = it.next().unwrap_or("");
        let refused = it.any(|p| {
            p.strip_prefix("q=")
                .and_then(|q| q.parse::<f32>().ok())
                .is_some_and(|q| q == 0.0)
        });
        (coding.eq_ignore_ascii_case("gzip") || coding == "*") && !refused
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    static SITE: &[EmbeddedFile] = &[
        ("index.html", b"<html>", None),
        ("pkg/a.js", b"js", None),
        ("pkg/a_bg.wasm", b"\0asm", Some(b"gz")),
        ("style.css", b"body{}", None),
    ];

    fn body(f: Option<WebFile>) -> Option<(Vec<u8>, bool)> {
        f.map(|f| (f.bytes.into_owned(), f.gzip))
    }

    #[test]
    fn embedded_files_are_found_by_path() {
        assert_eq!(
            body(lookup(SITE, "index.html", true)),
            Some((b"<html>".to_vec(), false))
        );
        assert_eq!(
            body(lookup(SITE, "pkg/a_bg.wasm", false)),
            Some((b"\0asm".to_vec(), false))
        );
        assert_eq!(
            body(lookup(SITE, "pkg/a_bg.wasm", true)),
            Some((b"gz".to_vec(), true))
        );
        assert_eq!(body(lookup(SITE, "pkg", true)), None);
        assert_eq!(body(lookup(SITE, "missing.js", true)), None);
        assert!(WebSource::Embedded(SITE).describe().contains("4 files"));
    }

    #[test]
    fn accept_encoding_is_read_like_a_browser_sends_it() {
        assert!(accepts_gzip("gzip, deflate, br, zstd"));
        assert!(accepts_gzip("br;q=1.0, GZIP;q=0.5"));
        assert!(accepts_gzip("*"));
        assert!(!accepts_gzip(""));
        assert!(!accepts_gzip("br, deflate"));
        assert!(!accepts_gzip("gzip;q=0, br"));
    }

    #[test]
    fn embedded_gzip_is_the_same_file() {
        use std::io::Read as _;
        // Built by `cargo xtask test` (the site embedded): the WASM must be there, gzipped.
        // A plain `cargo test` embeds nothing and checks only the empty table.
        if option_env!("SWARMDECK_WEB_DIST").is_some() {
            let wasm = generated::EMBEDDED
                .iter()
                .find(|(p, _, _)| p.ends_with(".wasm"));
            assert!(
                wasm.is_some_and(|(_, _, gz)| gz.is_some()),
                "no gzipped WASM"
            );
        }
        for (path, raw, gz) in generated::EMBEDDED {
            if let Some(gz) = gz {
                let mut out = Vec::new();
                flate2::read::GzDecoder::new(*gz)
                    .read_to_end(&mut out)
                    .expect("gunzip");
                assert_eq!(&out[..], *raw, "{path}");
            }
        }
    }

    #[test]
    fn the_generated_table_is_sorted() {
        // Binary search needs it; the build script sorts it.
        assert!(generated::EMBEDDED.windows(2).all(|w| w[0].0 < w[1].0));
    }
}
