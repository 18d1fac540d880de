//! Finding the stock Python client (cflib from PyPI) for the interop tests, shared by
//! `protocol/tests/cflib_interop.rs` and `server/tests/cflib_interop.rs` (the latter includes
//! this file with `#[path]`), and the stock PC client (cfclient, with PyQt6) for
//! `server/tests/cfclient_interop.rs`.
//!
//! The Python is `$SWARMDECK_CFLIB_PYTHON`, else `target/pyenv/bin/python`, created with
//! `python3 -m venv target/pyenv && target/pyenv/bin/pip install cflib==CFLIB_VERSION` if absent
//! (as `cargo xtask test` does). Without it a test fails, unless `SWARMDECK_SKIP_CFLIB=1` is set
//! outside CI (`CI=true` always fails). cfclient is never set up here nor skipped: see
//! [`cfclient_python`].

#![allow(dead_code)] // Each test that includes this file uses part of it.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

/// The cflib release the interop tests pin.
pub const CFLIB_VERSION: &str = "0.1.34";
/// The stock PC client's release `server/tests/cfclient_interop.rs` pins (xtask's
/// `CFCLIENT_SPEC` installs the same).
pub const CFCLIENT_VERSION: &str = "2026.8.1";
/// The PyQt6 release that test pins (xtask's `PYQT6_SPEC` installs the same).
pub const PYQT6_VERSION: &str = "6.7.1";

fn workspace_target() -> PathBuf {
    std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../target"))
}

/// The venv's Python with cflib installed, creating the venv if needed; or why not.
pub fn cflib_python() -> Result<PathBuf, String> {
    let venv = workspace_target().join("pyenv");
    let python = venv.join("bin/python");
    let has_cflib = |py: &Path| {
        Command::new(py)
            .args([
                "-c",
                &format!(
                    "import importlib.metadata as m; assert m.version('cflib') == '{CFLIB_VERSION}'"
                ),
            ])
            .stderr(Stdio::null())
            .status()
            .is_ok_and(|s| s.success())
    };
    if let Some(p) = std::env::var_os("SWARMDECK_CFLIB_PYTHON") {
        let p = PathBuf::from(p);
        return if has_cflib(&p) {
            Ok(p)
        } else {
            Err(format!("{} has no cflib {CFLIB_VERSION}", p.display()))
        };
    }
    if python.exists() && has_cflib(&python) {
        return Ok(python);
    }
    let run = |cmd: &mut Command| -> Result<(), String> {
        let out = cmd.output().map_err(|e| format!("{cmd:?}: {e}"))?;
        if out.status.success() {
            Ok(())
        } else {
            Err(format!(
                "{cmd:?} failed: {}",
                String::from_utf8_lossy(&out.stderr)
            ))
        }
    };
    if !python.exists() {
        run(Command::new("python3").args(["-m", "venv"]).arg(&venv))?;
    }
    run(Command::new(venv.join("bin/pip")).args([
        "install",
        "--quiet",
        &format!("cflib=={CFLIB_VERSION}"),
    ]))?;
    if has_cflib(&python) {
        Ok(python)
    } else {
        Err(format!(
            "cflib {CFLIB_VERSION} not importable from {}",
            python.display()
        ))
    }
}

/// The Python to run cflib with; `None` when the test is to be skipped (only outside CI, with
/// `SWARMDECK_SKIP_CFLIB=1`). Panics, failing the test, when cflib cannot be set up otherwise.
pub fn cflib_python_or_skip() -> Option<PathBuf> {
    match cflib_python() {
        Ok(p) => Some(p),
        Err(why) => {
            let ci = std::env::var("CI").is_ok_and(|v| v == "true" || v == "1");
            if !ci && std::env::var("SWARMDECK_SKIP_CFLIB").is_ok_and(|v| v == "1") {
                println!(
                    "SKIPPED: cflib {CFLIB_VERSION} unavailable ({why}); SWARMDECK_SKIP_CFLIB=1"
                );
                return None;
            }
            panic!(
                "cflib {CFLIB_VERSION} is needed for this test and could not be set up: {why}\n\
                 install it with `python3 -m venv target/pyenv && target/pyenv/bin/pip install cflib=={CFLIB_VERSION}`, \
                 or set SWARMDECK_CFLIB_PYTHON; outside CI, SWARMDECK_SKIP_CFLIB=1 skips the test"
            );
        }
    }
}

/// The Python with cfclient `CFCLIENT_VERSION` and PyQt6 `PYQT6_VERSION`:
/// `$SWARMDECK_CFCLIENT_PYTHON`, else `target/pyenv/bin/python` (which `cargo xtask pyenv`
/// and `cargo xtask test` set up). Panics, failing the test with what to do, when it has not
/// got them: this test is never skipped.
pub fn cfclient_python() -> PathBuf {
    let (python, from) = match std::env::var_os("SWARMDECK_CFCLIENT_PYTHON") {
        Some(p) => (PathBuf::from(p), "$SWARMDECK_CFCLIENT_PYTHON"),
        None => (
            workspace_target().join("pyenv/bin/python"),
            "the project's venv",
        ),
    };
    let check = format!(
        "import importlib.metadata as m\n\
         for name, version in (('cfclient', '{CFCLIENT_VERSION}'), ('PyQt6', '{PYQT6_VERSION}')):\n\
         \x20   got = m.version(name)\n\
         \x20   assert got == version, f'{{name}} {{got}} installed, {{version}} pinned'\n\
         import cfclient, PyQt6.QtWidgets\n"
    );
    let out = Command::new(&python).args(["-c", &check]).output();
    match out {
        Ok(o) if o.status.success() => python,
        Ok(o) => panic!(
            "{from} ({}) lacks cfclient {CFCLIENT_VERSION} with PyQt6 {PYQT6_VERSION}:\n{}\n\
             run `cargo xtask pyenv` (it installs them into target/pyenv), or point \
             SWARMDECK_CFCLIENT_PYTHON at a Python that has them",
            python.display(),
            String::from_utf8_lossy(&o.stderr).trim()
        ),
        Err(e) => panic!(
            "{from} ({}) cannot be run: {e}\nrun `cargo xtask pyenv` (it creates target/pyenv \
             with cfclient {CFCLIENT_VERSION} and PyQt6 {PYQT6_VERSION}), or point \
             SWARMDECK_CFCLIENT_PYTHON at a Python that has them",
            python.display()
        ),
    }
}
