//! Embeds the web console in the `swarmdeck` binary when `SWARMDECK_WEB_DIST` names the built
//! site (`cargo xtask run` and the browser tests set it to `target/web/`), so a released binary
//! serves the page without the source tree. Without it the table is empty and the server serves
//! the page from a folder (`--web-dir`, or `web/` beside the binary).
//!
//! Text and WASM files are also embedded gzipped (the 4 MB WASM is 1.3 MB so), served to
//! browsers that accept it.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

fn main() {
    println!("cargo:rerun-if-env-changed=SWARMDECK_WEB_DIST");
    let out_dir = PathBuf::from(std::env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    let mut files = Vec::new();
    if let Some(dist) = std::env::var_os("SWARMDECK_WEB_DIST") {
        // A relative path is taken from the workspace root (the build script runs in `server/`).
        let manifest_dir =
            PathBuf::from(std::env::var_os("CARGO_MANIFEST_DIR").expect("set by cargo"));
        let dist = manifest_dir.parent().unwrap_or(&manifest_dir).join(dist);
        if !dist.join("index.html").is_file() {
            panic!(
                "SWARMDECK_WEB_DIST={} holds no index.html (run `cargo xtask build-web`)",
                dist.display()
            );
        }
        collect(&dist, &dist, &mut files);
        files.sort();
    }
    let mut code = String::from(
        "/// The embedded site: (path relative to the site root, bytes, gzipped bytes if worth it),\n\
         /// sorted by path.\n\
         pub static EMBEDDED: &[super::EmbeddedFile] = &[\n",
    );
    let gz_dir = out_dir.join("web-gz");
    std::fs::create_dir_all(&gz_dir).expect("creating OUT_DIR/web-gz");
    for (i, (rel, abs)) in files.iter().enumerate() {
        println!("cargo:rerun-if-changed={}", abs.display());
        let gz = gzipped(abs).map(|bytes| {
            let path = gz_dir.join(format!("{i}.gz"));
            std::fs::write(&path, bytes).expect("writing a gzipped file");
            format!("Some(include_bytes!({:?}))", path.display().to_string())
        });
        writeln!(
            code,
            "    ({rel:?}, include_bytes!({:?}), {}),",
            abs.display().to_string(),
            gz.as_deref().unwrap_or("None")
        )
        .expect("writing to a String");
    }
    code.push_str("];\n");
    std::fs::write(out_dir.join("embedded_web.rs"), code).expect("writing embedded_web.rs");
}

/// The file gzipped, if it is of a compressible kind and compression saves a tenth or more.
fn gzipped(path: &Path) -> Option<Vec<u8>> {
    use std::io::Write as _;
    let ext = path.extension()?.to_str()?;
    if !matches!(ext, "wasm" | "js" | "html" | "css" | "json" | "svg") {
        return None;
    }
    let raw = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut enc = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::best());
    enc.write_all(&raw).expect("gzip into memory");
    let gz = enc.finish().expect("gzip into memory");
    (gz.len() * 10 <= raw.len() * 9).then_some(gz)
}

/// Every file under `dir`, as (path relative to `root` with `/` separators, absolute path).
fn collect(root: &Path, dir: &Path, out: &mut Vec<(String, PathBuf)>) {
    println!("cargo:rerun-if-changed={}", dir.display());
    let entries = std::fs::read_dir(dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display()));
    for entry in entries {
        let path = entry.expect("reading a directory entry").path();
        if path.is_dir() {
            collect(root, &path, out);
        } else if path.is_file() {
            let rel = path
                .strip_prefix(root)
                .expect("under the root")
                .components()
                .map(|c| c.as_os_str().to_string_lossy().into_owned())
                .collect::<Vec<_>>()
                .join("/");
            let abs = path.canonicalize().unwrap_or(path);
            out.push((rel, abs));
        }
    }
}
