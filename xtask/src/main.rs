//! `cargo xtask`: the commands a human or CI runs.
//!
//! - `cargo xtask test`: everything CI checks, in order, failing fast.
//! - `cargo xtask run [-- ARGS]`: builds the web console and the `swarmdeck` binary (release)
//!   and runs it with ARGS.
//! - `cargo xtask build-web`: builds the WASM console and assembles the site in `target/web/`.
//! - `cargo xtask bench-web`: frame times of the console at 10, 100 and 1000 drones in headless
//!   Chromium, and the gzipped WASM size.
//! - `cargo xtask bench-peers [OUT]`: our simulator's throughput side by side with peer simulators.
//! - `cargo xtask robustness [-- ARGS]`: the robustness matrix (`swarmdeck robustness`), written
//!   into BENCHMARKS.md between its markers.
//! - `cargo xtask pyenv`: the Python venv the interop tests use (`target/pyenv`: cflib, mcap,
//!   cfclient with PyQt6), as `cargo xtask test` makes it.
//! - `cargo xtask pil [ARGS]`: processor-in-the-loop, a scenario flown by the firmware on QEMU's
//!   emulated STM32F405 (`pil.rs`, `docs/pil.md`); `cargo xtask pil-check`: the CI step alone.
//! - `cargo xtask crazyflie-app`: the out-of-tree app for the stock Crazyflie firmware: the
//!   static library with its symbol, flash and RAM checks, and `cf2.bin` when
//!   `CRAZYFLIE_FIRMWARE_DIR` names a firmware checkout (`crazyflie_app.rs`).
//!
//! Only std, anyhow and `object` (reading the app's archive): this crate must build before
//! anything else works.

mod crazyflie_app;

use std::env;
use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};

mod pil;

/// Bare-metal target of the Crazyflie 2.x (STM32F405, Cortex-M4F).
pub(crate) const FIRMWARE_TARGET: &str = "thumbv7em-none-eabihf";

/// The browser's target.
const WASM_TARGET: &str = "wasm32-unknown-unknown";

/// The wasm-bindgen CLI version: must equal the `wasm-bindgen` crate's in `Cargo.lock`.
const WASM_BINDGEN_VERSION: &str = "0.2.130";

/// Debian's Chromium, which the browser tests drive.
const CHROMIUM: &str = "/usr/bin/chromium";

/// The browser tests' folder (own `package.json`), relative to the workspace root.
const E2E_DIR: &str = "tests/e2e";

/// The peer benchmark harness, relative to the workspace root (outside this repository).
const PEERS_SCRIPT: &str = "../shared/bench/peers/bench_peers.sh";

/// Default `OURS_CMD` for the peer benchmark; `{N}` is replaced by the harness.
const OURS_CMD: &str = "target/release/swarmdeck bench sim --drones {N} --secs 5";

const USAGE: &str = "\
usage: cargo xtask <command>

commands:
  test               everything CI checks (fmt, clippy, firmware build, Python venv, tests,
                     a 60 s fuzz run of the CRTP decoder, benches compile)
  run [-- ARGS]      build the web console and the swarmdeck binary (release), run it with ARGS
  build-web          build the WASM console (release) and assemble the site in target/web/
  bench-web          frame time at 10, 100 and 1000 drones in headless Chromium, gzipped WASM size
  bench-peers [OUT]  build release, then run ../shared/bench/peers/bench_peers.sh with our
                     simulator in the same run (OUT defaults to out/bench-peers.jsonl;
                     SETS, PEERS, OURS_NS etc. are passed through to the script)
  crazyflie-app      build the Crazyflie app library (firmware/crazyflie-app) for the STM32F405,
                     check its symbols and its flash and RAM budget; with CRAZYFLIE_FIRMWARE_DIR
                     set to a crazyflie-firmware checkout, also build cf2.bin with it
  robustness [-- ARGS]
                     build release, fly every scenario under every perturbation of the
                     robustness matrix (`swarmdeck robustness ARGS`), and write its table into
                     BENCHMARKS.md between the robustness markers
  pyenv              make target/pyenv, the Python venv of the interop tests (cflib, mcap,
                     cfclient with PyQt6 from PyPI; Debian's Qt libraries when missing)
  pil [ARGS]         processor-in-the-loop: install qemu-system-arm if missing, build the
                     guest for thumbv7em-none-eabihf, fly a scenario with the firmware on the
                     emulated STM32F405 against the simulator (`--scenario hover|step --json`;
                     `--help` for the rest) and compare it with the host build
  pil-check          the CI step alone: hover and step must match the host build and fit the
                     stack budget, and a guest with one parameter changed must be caught
";

fn main() -> ExitCode {
    match real_main() {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("xtask: error: {err:#}");
            ExitCode::FAILURE
        }
    }
}

fn real_main() -> Result<()> {
    let mut args = env::args_os().skip(1);
    let Some(command) = args.next() else {
        eprint!("{USAGE}");
        bail!("no command given");
    };
    let rest: Vec<OsString> = args.collect();
    match command.to_str() {
        Some("test") => {
            if !rest.is_empty() {
                bail!("`test` takes no arguments");
            }
            test()
        }
        Some("run") => run(&rest),
        Some("build-web") => build_web().map(|_| ()),
        Some("bench-web") => bench_web(),
        Some("bench-peers") => bench_peers(&rest),
        Some("robustness") => robustness(&rest),
        Some("pyenv") => {
            if !rest.is_empty() {
                bail!("`pyenv` takes no arguments");
            }
            ensure_cflib_venv()
        }
        Some("pil") => pil::pil(&rest),
        Some("pil-check") => pil::check(),
        Some("crazyflie-app") => crazyflie_app::crazyflie_app(&rest),
        Some("help" | "-h" | "--help") => {
            print!("{USAGE}");
            Ok(())
        }
        _ => {
            eprint!("{USAGE}");
            bail!("unknown command {command:?}");
        }
    }
}

// ---------------------------------------------------------------------------------------------
// test
// ---------------------------------------------------------------------------------------------

/// One step of `cargo xtask test`.
struct Step {
    /// What is printed before and after the step.
    name: &'static str,
    /// How the step runs.
    action: Action,
}

/// What a step does.
enum Action {
    /// `cargo ARGS` in the workspace root.
    Cargo(&'static [&'static str]),
    /// Any other program with its arguments.
    #[allow(dead_code, reason = "for later steps: Python interop")]
    Program(&'static str, &'static [&'static str]),
    /// Rust code.
    Func(fn() -> Result<()>),
}

/// Everything CI checks, in order. Add later steps (browser tests, fuzzing, interop) here.
fn test_steps() -> Vec<Step> {
    vec![
        Step {
            name: "rustup targets",
            action: Action::Func(ensure_targets),
        },
        Step {
            name: "rustfmt",
            action: Action::Cargo(&["fmt", "--all", "--", "--check"]),
        },
        Step {
            name: "clippy",
            action: Action::Cargo(&[
                "clippy",
                "--workspace",
                "--all-targets",
                "--",
                "-D",
                "warnings",
            ]),
        },
        Step {
            name: "firmware bare-metal build",
            action: Action::Cargo(&[
                "build",
                "-p",
                "swarmdeck-firmware",
                "--target",
                FIRMWARE_TARGET,
                "--release",
            ]),
        },
        Step {
            name: "crazyflie app: library, symbols, flash and RAM",
            action: Action::Func(|| {
                let lib = crazyflie_app::build_library()?;
                crazyflie_app::check_library(&lib)
            }),
        },
        Step {
            name: "clippy (web, wasm32)",
            action: Action::Cargo(&[
                "clippy",
                "-p",
                "swarmdeck-web",
                "--target",
                WASM_TARGET,
                "--",
                "-D",
                "warnings",
            ]),
        },
        Step {
            // Before the tests: from here on the server is built with the console embedded.
            name: "build-web",
            action: Action::Func(|| build_web().map(|_| ())),
        },
        Step {
            name: "python venv with cflib, mcap and cfclient",
            action: Action::Func(ensure_cflib_venv),
        },
        Step {
            name: "tests",
            action: Action::Cargo(&["test", "--workspace"]),
        },
        Step {
            name: "processor-in-the-loop (QEMU STM32F405: hover, step)",
            action: Action::Func(pil::check),
        },
        Step {
            name: "fuzz the CRTP decoder (60 s)",
            action: Action::Cargo(&[
                "run",
                "--release",
                "--quiet",
                "-p",
                "swarmdeck-protocol",
                "--example",
                "fuzz_decode",
                "--",
                "60",
            ]),
        },
        Step {
            // In the test profile (shared with the tests step): that they build and link is the
            // point; the optimised bench build is what `cargo bench` does when measuring.
            name: "benches compile",
            action: Action::Cargo(&["test", "--workspace", "--benches", "--no-run"]),
        },
        Step {
            name: "browser tests (tests/e2e, headless Chromium)",
            action: Action::Func(browser_tests),
        },
    ]
}

fn test() -> Result<()> {
    let steps = test_steps();
    let total = steps.len();
    let started = Instant::now();
    let mut timings = Vec::with_capacity(total);
    for (i, step) in steps.iter().enumerate() {
        eprintln!("\n==> [{}/{total}] {}", i + 1, step.name);
        let step_started = Instant::now();
        let result = match &step.action {
            Action::Cargo(args) => run_status(cargo().args(*args)),
            Action::Program(program, args) => run_status(Command::new(program).args(*args)),
            Action::Func(f) => f(),
        };
        let took = step_started.elapsed();
        if let Err(err) = result {
            eprintln!(
                "==> [{}/{total}] {} FAILED after {}",
                i + 1,
                step.name,
                fmt_duration(took)
            );
            return Err(err.context(format!("step `{}` failed", step.name)));
        }
        eprintln!(
            "==> [{}/{total}] {} ok ({})",
            i + 1,
            step.name,
            fmt_duration(took)
        );
        timings.push((step.name, took));
    }
    eprintln!(
        "\n==> all {total} steps passed in {}",
        fmt_duration(started.elapsed())
    );
    for (name, took) in timings {
        eprintln!("    {:>8}  {name}", fmt_duration(took));
    }
    Ok(())
}

/// Installs the bare-metal and browser targets (idempotent).
fn ensure_targets() -> Result<()> {
    ensure_target(FIRMWARE_TARGET)?;
    ensure_target(WASM_TARGET)
}

/// Installs one target (idempotent); without rustup, checks it is in the sysroot.
pub(crate) fn ensure_target(target: &str) -> Result<()> {
    let mut rustup = Command::new("rustup");
    rustup.args(["target", "add", target]);
    match run_status(&mut rustup) {
        Ok(()) => Ok(()),
        Err(err) if which("rustup").is_none() => {
            let out = Command::new(env::var_os("RUSTC").unwrap_or_else(|| "rustc".into()))
                .args(["--print", "sysroot"])
                .output()
                .context("running `rustc --print sysroot`")?;
            let sysroot = PathBuf::from(String::from_utf8_lossy(&out.stdout).trim());
            let lib = sysroot.join("lib/rustlib").join(target);
            if lib.is_dir() {
                eprintln!(
                    "rustup not found; {target} is already in {}",
                    sysroot.display()
                );
                Ok(())
            } else {
                Err(err.context(format!(
                    "rustup not found and target {target} is not installed in {}",
                    sysroot.display()
                )))
            }
        }
        Err(err) => Err(err),
    }
}

/// The stock Crazyflie Python client, the interop peer of the protocol tests.
const CFLIB_SPEC: &str = "cflib==0.1.34";

/// Foxglove's Python MCAP reader, the interop peer of the flight recorder
/// (`server/tests/mcap_interop.rs` pins the same version).
const MCAP_SPEC: &str = "mcap==1.6.0";

/// The stock PC client, driven on Qt's offscreen platform by `server/tests/cfclient_interop.rs`
/// (`protocol/tests/support/cflib.rs` pins the same versions). cfclient 2026.8.1 asks for
/// `cflib~=0.1.34` and `PyQt6~=6.7.1`; its GUI stack is pinned here too.
const CFCLIENT_SPEC: &str = "cfclient==2026.8.1";
const PYQT6_SPEC: &str = "PyQt6==6.7.1";
const CFCLIENT_GUI_SPECS: &[&str] = &["PyQt6-Qt6==6.7.3", "pyqtgraph==0.14.0", "vispy==0.16.2"];

/// Debian's libraries that PyQt6's wheels load and do not ship (Qt's offscreen platform
/// needs them even without a display).
const QT_RUNTIME_DEBS: &[&str] = &[
    "libegl1",
    "libgl1",
    "libxkbcommon0",
    "libfontconfig1",
    "libdbus-1-3",
    "libglib2.0-0",
];

/// Makes `target/pyenv` a Python venv with cflib, mcap and cfclient with PyQt6 (from PyPI),
/// unless it already has them at the pinned versions, and checks that Qt starts on its
/// offscreen platform (installing Debian's Qt runtime libraries when it does not). The
/// interop tests find it there (or through `SWARMDECK_CFLIB_PYTHON`,
/// `SWARMDECK_CFCLIENT_PYTHON`).
fn ensure_cflib_venv() -> Result<()> {
    let venv = target_dir().join("pyenv");
    let python = venv.join("bin/python");
    // `name==version` is installed and `module` imports.
    let has = |python: &Path, spec: &str, module: &str| {
        let (name, version) = spec.split_once("==").unwrap_or((spec, ""));
        Command::new(python)
            .args([
                "-c",
                &format!(
                    "import importlib.metadata as m, {module}; \
                     assert m.version('{name}') == '{version}'"
                ),
            ])
            .env("QT_QPA_PLATFORM", "offscreen")
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .status()
            .is_ok_and(|s| s.success())
    };
    let wanted = [
        (CFLIB_SPEC, "cflib"),
        (MCAP_SPEC, "mcap.reader"),
        (CFCLIENT_SPEC, "cfclient"),
        (PYQT6_SPEC, "PyQt6.QtWidgets"),
    ];
    let has_all = |python: &Path| {
        wanted
            .iter()
            .all(|(spec, module)| has(python, spec, module))
    };
    if has_all(&python) && qt_offscreen_starts(&python) {
        eprintln!(
            "{} already has {CFLIB_SPEC}, {MCAP_SPEC}, {CFCLIENT_SPEC}",
            venv.display()
        );
        return Ok(());
    }
    if !python.exists() {
        let system_python =
            which("python3").context("python3 is needed for the Python interop tests")?;
        run_status(
            Command::new(&system_python)
                .arg("-m")
                .arg("venv")
                .arg(&venv),
        )
        .context("creating the Python venv (Debian: apt-get install python3-venv)")?;
    }
    // `python -m pip`, not `bin/pip`: a copied venv's pip script names its old home.
    let specs = [CFLIB_SPEC, MCAP_SPEC, CFCLIENT_SPEC, PYQT6_SPEC]
        .into_iter()
        .chain(CFCLIENT_GUI_SPECS.iter().copied());
    run_status(
        Command::new(&python)
            .args([
                "-m",
                "pip",
                "install",
                "--quiet",
                "--disable-pip-version-check",
            ])
            .args(specs),
    )
    .context("pip install the Python interop peers (cflib, mcap, cfclient)")?;
    for (spec, module) in wanted {
        if !has(&python, spec, module) {
            bail!(
                "{spec} installed but `import {module}` fails in {}",
                venv.display()
            );
        }
    }
    if !qt_offscreen_starts(&python) {
        eprintln!("==> Qt does not start offscreen: installing {QT_RUNTIME_DEBS:?}");
        let install = || {
            run_status(
                Command::new("apt-get")
                    .args(["install", "-y", "--no-install-recommends"])
                    .args(QT_RUNTIME_DEBS),
            )
        };
        if install().is_err() {
            run_status(Command::new("apt-get").arg("update"))?;
            install()?;
        }
        if !qt_offscreen_starts(&python) {
            bail!(
                "PyQt6 is installed in {} but a QApplication does not start on Qt's offscreen \
                 platform (run `QT_QPA_PLATFORM=offscreen {} -c 'from PyQt6 import QtWidgets; \
                 QtWidgets.QApplication([])'` to see why)",
                venv.display(),
                python.display()
            );
        }
    }
    Ok(())
}

/// A `QApplication` starts on Qt's offscreen platform with this Python.
fn qt_offscreen_starts(python: &Path) -> bool {
    Command::new(python)
        .args([
            "-c",
            "from PyQt6 import QtWidgets; QtWidgets.QApplication([]).platformName()",
        ])
        .env("QT_QPA_PLATFORM", "offscreen")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

// ---------------------------------------------------------------------------------------------
// run
// ---------------------------------------------------------------------------------------------

fn run(args: &[OsString]) -> Result<()> {
    // `cargo xtask run -- ARGS` passes `--` through on some cargo versions; drop it.
    let args = match args.first() {
        Some(first) if first == "--" => &args[1..],
        _ => args,
    };
    build_frontend()?;
    let binary = build_server_release()?;
    eprintln!("==> {} {}", binary.display(), display_args(args));
    let status = Command::new(&binary)
        .args(args)
        .status()
        .with_context(|| format!("starting {}", binary.display()))?;
    if !status.success() {
        // The binary printed its own error; pass its exit code on.
        std::process::exit(status.code().unwrap_or(1));
    }
    Ok(())
}

/// Builds the WASM frontend (`web/`) into `target/web/`, so `swarmdeck` can serve it.
fn build_frontend() -> Result<()> {
    build_web().map(|_| ())
}

// ---------------------------------------------------------------------------------------------
// build-web, browser tests, bench-web
// ---------------------------------------------------------------------------------------------

/// The pinned wasm-bindgen CLI in `target/tools`, installed there when missing or of another
/// version.
fn ensure_wasm_bindgen() -> Result<PathBuf> {
    let root = target_dir().join("tools");
    let bin = root
        .join("bin")
        .join(format!("wasm-bindgen{}", env::consts::EXE_SUFFIX));
    let version_ok = |bin: &Path| {
        Command::new(bin)
            .arg("--version")
            .output()
            .is_ok_and(|o| String::from_utf8_lossy(&o.stdout).contains(WASM_BINDGEN_VERSION))
    };
    if version_ok(&bin) {
        return Ok(bin);
    }
    eprintln!(
        "==> installing wasm-bindgen-cli {WASM_BINDGEN_VERSION} into {} (a few minutes, once)",
        root.display()
    );
    // No `--locked`: the CLI's own lockfile names a crate version the registry here lacks.
    run_status(cargo().args(["install", "--root"]).arg(&root).args([
        "wasm-bindgen-cli",
        "--version",
        WASM_BINDGEN_VERSION,
    ]))?;
    if !version_ok(&bin) {
        bail!(
            "installed wasm-bindgen-cli but {} is not version {WASM_BINDGEN_VERSION}",
            bin.display()
        );
    }
    Ok(bin)
}

/// Copies the files of `from` into `to`, recursively.
fn copy_tree(from: &Path, to: &Path) -> Result<()> {
    std::fs::create_dir_all(to).with_context(|| format!("creating {}", to.display()))?;
    for entry in std::fs::read_dir(from).with_context(|| format!("reading {}", from.display()))? {
        let entry = entry?;
        let dest = to.join(entry.file_name());
        if entry.file_type()?.is_dir() {
            copy_tree(&entry.path(), &dest)?;
        } else {
            std::fs::copy(entry.path(), &dest).with_context(|| {
                format!("copying {} to {}", entry.path().display(), dest.display())
            })?;
        }
    }
    Ok(())
}

/// Builds `swarmdeck-web` for wasm32 (release), runs wasm-bindgen, and assembles the site in
/// `target/web/` (`index.html`, CSS, `pkg/`). Returns the site folder.
fn build_web() -> Result<PathBuf> {
    let root = workspace_root();
    ensure_target(WASM_TARGET)?;
    let wasm_bindgen = ensure_wasm_bindgen()?;
    eprintln!("==> building swarmdeck-web ({WASM_TARGET}, release)");
    run_status(cargo().args([
        "build",
        "-p",
        "swarmdeck-web",
        "--target",
        WASM_TARGET,
        "--release",
    ]))?;
    let wasm = target_dir()
        .join(WASM_TARGET)
        .join("release")
        .join("swarmdeck_web.wasm");
    let site = target_dir().join("web");
    if site.exists() {
        std::fs::remove_dir_all(&site).with_context(|| format!("removing {}", site.display()))?;
    }
    run_status(
        Command::new(&wasm_bindgen)
            .args(["--target", "web", "--no-typescript", "--out-dir"])
            .arg(site.join("pkg"))
            .arg(&wasm),
    )?;
    copy_tree(&root.join("assets"), &site)?;
    for needed in [
        "index.html",
        "style.css",
        "pkg/swarmdeck_web.js",
        "pkg/swarmdeck_web_bg.wasm",
    ] {
        if !site.join(needed).is_file() {
            bail!("the site in {} lacks {needed}", site.display());
        }
    }
    let wasm_bytes = std::fs::metadata(site.join("pkg/swarmdeck_web_bg.wasm"))?.len();
    let _ = WEB_DIST.set(site.clone());
    eprintln!(
        "==> site in {} (WASM {:.2} MB)",
        site.display(),
        wasm_bytes as f64 / 1e6
    );
    Ok(site)
}

/// Installs Debian's Chromium when it is missing (the machines run as root).
fn ensure_chromium() -> Result<()> {
    if Path::new(CHROMIUM).is_file() {
        return Ok(());
    }
    eprintln!("==> {CHROMIUM} missing: installing Debian's chromium");
    if run_status(Command::new("apt-get").args(["install", "-y", "chromium"])).is_err() {
        run_status(Command::new("apt-get").arg("update"))?;
        run_status(Command::new("apt-get").args(["install", "-y", "chromium"]))?;
    }
    if !Path::new(CHROMIUM).is_file() {
        bail!("installed chromium but {CHROMIUM} does not exist");
    }
    Ok(())
}

/// `npm ci` in `tests/e2e` unless its `node_modules` is already as locked.
fn ensure_e2e_node_modules() -> Result<PathBuf> {
    let dir = workspace_root().join(E2E_DIR);
    let installed = dir.join("node_modules/.package-lock.json");
    let lock = dir.join("package-lock.json");
    let fresh = match (std::fs::metadata(&installed), std::fs::metadata(&lock)) {
        (Ok(i), Ok(l)) => i.modified().ok() >= l.modified().ok(),
        _ => false,
    };
    if !fresh {
        run_status(
            Command::new("npm")
                .args(["ci", "--no-audit", "--no-fund"])
                .current_dir(&dir),
        )
        .context("npm ci in tests/e2e")?;
    }
    Ok(dir)
}

/// The browser tests: headless Chromium against the real server with simulated drones.
fn browser_tests() -> Result<()> {
    ensure_chromium()?;
    let dir = ensure_e2e_node_modules()?;
    if WEB_DIST.get().is_none() {
        build_web()?;
    }
    // The server the tests start, with the console embedded, copied out of the source tree: the
    // page it serves is its own, as a released binary's would be.
    run_status(cargo().args(["build", "-p", "swarmdeck-server", "--bin", "swarmdeck"]))?;
    let name = format!("swarmdeck{}", env::consts::EXE_SUFFIX);
    let away = env::temp_dir().join(format!("swarmdeck-e2e-{}", std::process::id()));
    std::fs::create_dir_all(&away).with_context(|| format!("creating {}", away.display()))?;
    let bin = away.join(&name);
    std::fs::copy(target_dir().join("debug").join(&name), &bin)
        .with_context(|| format!("copying swarmdeck to {}", bin.display()))?;
    let result = run_status(
        Command::new("node")
            .args(["--test", "--test-concurrency=1", "console.test.mjs"])
            .env("SWARMDECK_BIN", &bin)
            .env("SWARMDECK_ROOT", workspace_root())
            .env("SWARMDECK_TARGET_DIR", target_dir())
            .current_dir(&dir),
    );
    let _ = std::fs::remove_dir_all(&away);
    result
}

fn bench_web() -> Result<()> {
    build_web()?;
    ensure_chromium()?;
    let dir = ensure_e2e_node_modules()?;
    run_status(
        Command::new("node")
            .arg("bench.mjs")
            .env("SWARMDECK_ROOT", workspace_root())
            .env("SWARMDECK_TARGET_DIR", target_dir())
            .current_dir(&dir),
    )
}

/// Builds `swarmdeck` in release and returns the path of the binary.
fn build_server_release() -> Result<PathBuf> {
    eprintln!("==> building swarmdeck (release)");
    run_status(cargo().args([
        "build",
        "--release",
        "-p",
        "swarmdeck-server",
        "--bin",
        "swarmdeck",
    ]))?;
    let binary = target_dir()
        .join("release")
        .join(format!("swarmdeck{}", env::consts::EXE_SUFFIX));
    if !binary.is_file() {
        bail!("built swarmdeck but {} does not exist", binary.display());
    }
    Ok(binary)
}

// ---------------------------------------------------------------------------------------------
// robustness
// ---------------------------------------------------------------------------------------------

/// The line before the robustness table in BENCHMARKS.md.
const ROBUSTNESS_BEGIN: &str = "<!-- robustness:begin (cargo xtask robustness writes below) -->";
/// The line after it.
const ROBUSTNESS_END: &str = "<!-- robustness:end -->";

/// Flies the robustness matrix and writes its markdown into BENCHMARKS.md.
fn robustness(args: &[OsString]) -> Result<()> {
    let binary = build_server_release()?;
    let args: Vec<&OsString> = args.iter().skip_while(|a| *a == "--").collect();
    eprintln!("==> swarmdeck robustness (a few minutes)");
    let out = Command::new(&binary)
        .arg("robustness")
        .args(args)
        .stderr(Stdio::inherit())
        .output()
        .with_context(|| format!("running {}", binary.display()))?;
    if !out.status.success() {
        bail!("swarmdeck robustness failed ({})", out.status);
    }
    let table = String::from_utf8(out.stdout).context("the table is not UTF-8")?;
    let path = workspace_root().join("BENCHMARKS.md");
    let text =
        std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
    let updated = splice_between(&text, ROBUSTNESS_BEGIN, ROBUSTNESS_END, &table)?;
    std::fs::write(&path, updated).with_context(|| format!("writing {}", path.display()))?;
    eprintln!("==> wrote the robustness matrix into {}", path.display());
    Ok(())
}

/// `text` with everything between the `begin` and `end` lines replaced by `body`.
fn splice_between(text: &str, begin: &str, end: &str, body: &str) -> Result<String> {
    let Some(b) = text.find(begin) else {
        bail!("BENCHMARKS.md has no line `{begin}`");
    };
    let after_begin = b + begin.len();
    let Some(e) = text[after_begin..].find(end) else {
        bail!("BENCHMARKS.md has no line `{end}` after `{begin}`");
    };
    let e = after_begin + e;
    Ok(format!(
        "{}\n\n{}\n{}",
        &text[..after_begin],
        body.trim_end(),
        &text[e..]
    ))
}

// ---------------------------------------------------------------------------------------------
// bench-peers
// ---------------------------------------------------------------------------------------------

fn bench_peers(args: &[OsString]) -> Result<()> {
    if args.len() > 1 {
        bail!("`bench-peers` takes at most one argument, the output .jsonl file");
    }
    let root = workspace_root();
    let script = root.join(PEERS_SCRIPT);
    let script = script.canonicalize().unwrap_or(script);
    if !script.is_file() {
        bail!("peer benchmark script not found at {}", script.display());
    }
    let out = match args.first() {
        // The script runs in the workspace root: anchor a relative path where we were started.
        Some(path) => env::current_dir()
            .context("reading the current directory")?
            .join(path),
        None => {
            let dir = root.join("out");
            std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
            dir.join("bench-peers.jsonl")
        }
    };
    build_server_release()?;
    let ours = env::var("OURS_CMD").unwrap_or_else(|_| OURS_CMD.to_owned());
    eprintln!(
        "==> OURS_CMD='{ours}' bash {} {}",
        script.display(),
        out.display()
    );
    run_status(
        Command::new("bash")
            .arg(&script)
            .arg(&out)
            .env("OURS_CMD", ours)
            .current_dir(&root),
    )?;
    eprintln!("==> results in {}", out.display());
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// helpers
// ---------------------------------------------------------------------------------------------

/// The site `build_web` assembled in this run, if it ran.
static WEB_DIST: OnceLock<PathBuf> = OnceLock::new();

/// `cargo`, as the one that started us (`CARGO`), run in the workspace root. Once the web console
/// is built, `SWARMDECK_WEB_DIST` points at it so `swarmdeck` embeds it (see `server/build.rs`).
pub(crate) fn cargo() -> Command {
    let mut cmd = Command::new(env::var_os("CARGO").unwrap_or_else(|| "cargo".into()));
    cmd.current_dir(workspace_root());
    if let Some(site) = WEB_DIST.get() {
        cmd.env("SWARMDECK_WEB_DIST", site);
    }
    cmd
}

/// The workspace root: xtask lives one folder below it.
pub(crate) fn workspace_root() -> PathBuf {
    let manifest_dir = Path::new(env!("CARGO_MANIFEST_DIR"));
    manifest_dir.parent().unwrap_or(manifest_dir).to_path_buf()
}

/// The cargo target directory (`CARGO_TARGET_DIR` if set, else `target/` in the root).
pub(crate) fn target_dir() -> PathBuf {
    match env::var_os("CARGO_TARGET_DIR") {
        Some(dir) => {
            let dir = PathBuf::from(dir);
            if dir.is_absolute() {
                dir
            } else {
                workspace_root().join(dir)
            }
        }
        None => workspace_root().join("target"),
    }
}

/// Runs a command with stdin closed (CI has none) and fails with its command line on error.
pub(crate) fn run_status(cmd: &mut Command) -> Result<()> {
    cmd.stdin(Stdio::null());
    let line = format!(
        "{} {}",
        cmd.get_program().to_string_lossy(),
        cmd.get_args()
            .map(|a| a.to_string_lossy().into_owned())
            .collect::<Vec<_>>()
            .join(" ")
    );
    eprintln!("$ {line}");
    let status = cmd
        .status()
        .with_context(|| format!("could not start `{line}`"))?;
    if !status.success() {
        bail!("`{line}` exited with {status}");
    }
    Ok(())
}

/// Looks a program up on `PATH`.
pub(crate) fn which(program: &str) -> Option<PathBuf> {
    env::split_paths(&env::var_os("PATH")?)
        .map(|dir| dir.join(format!("{program}{}", env::consts::EXE_SUFFIX)))
        .find(|path| path.is_file())
}

fn display_args(args: &[OsString]) -> String {
    args.iter()
        .map(|a| a.to_string_lossy().into_owned())
        .collect::<Vec<_>>()
        .join(" ")
}

fn fmt_duration(d: Duration) -> String {
    let secs = d.as_secs_f64();
    if secs < 60.0 {
        format!("{secs:.1}s")
    } else {
        format!("{}m{:04.1}s", secs as u64 / 60, secs % 60.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn test_steps_have_unique_names_and_install_targets_first() {
        let steps = test_steps();
        let mut names: Vec<&str> = steps.iter().map(|s| s.name).collect();
        assert_eq!(names.first(), Some(&"rustup targets"));
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), steps.len());
    }

    #[test]
    fn the_robustness_table_replaces_only_what_is_between_its_markers() {
        let text = format!("a\n{ROBUSTNESS_BEGIN}\nold\n{ROBUSTNESS_END}\nb\n");
        let out = splice_between(&text, ROBUSTNESS_BEGIN, ROBUSTNESS_END, "new\n").unwrap();
        assert_eq!(
            out,
            format!("a\n{ROBUSTNESS_BEGIN}\n\nnew\n{ROBUSTNESS_END}\nb\n")
        );
        assert!(splice_between("no markers", ROBUSTNESS_BEGIN, ROBUSTNESS_END, "x").is_err());
    }

    #[test]
    fn durations_print_in_seconds_then_minutes() {
        assert_eq!(fmt_duration(Duration::from_millis(1300)), "1.3s");
        assert_eq!(fmt_duration(Duration::from_secs(130)), "2m10.0s");
    }

    #[test]
    fn workspace_root_holds_the_workspace_manifest() {
        assert!(workspace_root().join("Cargo.toml").is_file());
        assert!(workspace_root().join("xtask").is_dir());
    }
}
