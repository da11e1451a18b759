//! `cargo xtask web [--build-only] [--port N]`: builds the browser page (the shared app in
//! wasm32, release; a WebGL2 build drawing with glow and a WebGPU one drawing with wgpu,
//! [`BUILDS`], both through wasm-opt, installing binaryen.js with npm when no recent native one
//! is there),
//! reports their sizes, and writes them into `target/site/`, the site alone (cargo's own
//! outputs of the `web` profile stay in `target/web/`), and serves it on 127.0.0.1 (a
//! secure context, as WebGPU requires). Installs the rustup target and wasm-bindgen-cli
//! 0.2.130 (the version of the `wasm-bindgen` crate) when missing.

use crate::{output, run};
use std::io::{BufRead, BufReader, Write};
use std::net::{TcpListener, TcpStream};
use std::path::{Path, PathBuf};

const WASM: &str = "wasm32-unknown-unknown";
const BINDGEN_VERSION: &str = "0.2.130";

/// The task: build, then serve unless `--build-only`.
pub fn web(args: &[String]) -> Result<(), String> {
    let mut build_only = false;
    let mut port = 8080u16;
    let mut rest = args.iter();
    while let Some(a) = rest.next() {
        match a.as_str() {
            "--build-only" => build_only = true,
            "--port" => {
                port = rest
                    .next()
                    .and_then(|p| p.parse::<u16>().ok())
                    .filter(|p| *p > 0)
                    .ok_or("--port needs a number 1-65535")?;
            }
            other => {
                return Err(format!(
                    "unknown argument {other:?}; usage: cargo xtask web [--build-only] [--port N]"
                ));
            }
        }
    }
    let site = build()?;
    if build_only {
        println!("{}", site.display());
        return Ok(());
    }
    serve(&site, port)
}

pub fn target_dir() -> PathBuf {
    std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("target"))
}

/// Builds the site; returns its folder.
pub fn build() -> Result<PathBuf, String> {
    let installed = output("rustup", &["target", "list", "--installed"]).unwrap_or_default();
    if !installed.lines().any(|l| l.trim() == WASM) {
        run("rustup", &["target", "add", WASM])?;
    }
    let has_bindgen =
        output("wasm-bindgen", &["--version"]).is_some_and(|v| v.contains(BINDGEN_VERSION));
    if !has_bindgen {
        eprintln!("xtask: installing wasm-bindgen-cli {BINDGEN_VERSION} (about 5 minutes, once)");
        // Without --locked: its lock file pins a crate version the registry lacks.
        run(
            "cargo",
            &["install", "wasm-bindgen-cli", "--version", BINDGEN_VERSION],
        )?;
    }
    let target = target_dir();
    // Not `target/web`: cargo keeps the `web` profile's host outputs (deps, build scripts,
    // fingerprints) there, and the site folder is what gets copied to a static host.
    let site = target.join("site");
    let mut sizes = Vec::new();
    for build in BUILDS {
        sizes.push(build_one(&build, &target, &site)?);
    }
    std::fs::copy("web/index.html", site.join("index.html"))
        .map_err(|e| format!("web/index.html: {e}"))?;
    std::fs::copy("web/hash.html", site.join("hash.html"))
        .map_err(|e| format!("web/hash.html: {e}"))?;
    remove_strays(&site)?;
    let json = target.join("wasm-size.json");
    std::fs::write(&json, format!("{{{}}}\n", sizes.join(", ")))
        .map_err(|e| format!("{}: {e}", json.display()))?;
    eprintln!("xtask: site in {}", site.display());
    Ok(site)
}

/// One of the page's wasm builds: its folder in the site and its cargo features.
struct WasmBuild {
    /// Its name in `target/wasm-size.json` and the messages.
    name: &'static str,
    /// Its folder in the site.
    dir: &'static str,
    /// Arguments to `cargo build` beyond the profile, package and target.
    features: &'static [&'static str],
    /// Run through `wasm-opt -Os --converge` (docs/web.md, Size): 11 % smaller raw, a few per
    /// cent larger gzip, about two minutes per build with binaryen.js.
    shrink: bool,
}

/// The page's builds. `index.html` loads the WebGPU one where the browser hands out a WebGPU
/// adapter, the WebGL2 one otherwise; `hash.html` the WebGL2 one. Neither has wgpu's WebGL2
/// path (naga translating WGSL at run time, wgpu-core, wgpu-hal: 2.4 MB): the WebGL2 build
/// draws with glow, its GLSL translated when the viewer is built (`viewer/build.rs`).
const BUILDS: [WasmBuild; 2] = [
    WasmBuild {
        name: "webgl",
        dir: "pkg",
        features: &[],
        shrink: true,
    },
    WasmBuild {
        name: "webgpu",
        dir: "pkg/webgpu",
        features: &["--no-default-features", "--features", "webgpu"],
        shrink: true,
    },
];

/// Builds `build` (the `web` profile: size-optimised), puts its
/// JS and wasm into the site, and reports its size; returns its `wasm-size.json` entry.
fn build_one(build: &WasmBuild, target: &Path, site: &Path) -> Result<String, String> {
    let mut args = vec![
        "build",
        "--profile",
        "web",
        "-p",
        "aaubot-web",
        "--target",
        WASM,
    ];
    args.extend_from_slice(build.features);
    run("cargo", &args)?;
    // Both builds write cargo's one output file: keep each one's copy, rewritten only when its
    // bytes change, so that an unchanged build is not bound and shrunk again.
    let wasm = target.join(WASM).join("web").join("aaubot_web.wasm");
    let kept = target
        .join(WASM)
        .join("web")
        .join(format!("aaubot_web-{}.wasm", build.name));
    let bytes = std::fs::read(&wasm).map_err(|e| format!("{}: {e}", wasm.display()))?;
    if std::fs::read(&kept).ok().as_deref() != Some(&bytes[..]) {
        std::fs::write(&kept, &bytes).map_err(|e| format!("{}: {e}", kept.display()))?;
    }
    let pkg = site.join(build.dir);
    std::fs::create_dir_all(&pkg).map_err(|e| format!("{}: {e}", pkg.display()))?;
    let bg = pkg.join("aaubot_web_bg.wasm");
    let modified = |p: &Path| std::fs::metadata(p).and_then(|m| m.modified()).ok();
    let fresh =
        matches!((modified(&bg), modified(&kept)), (Some(site), Some(built)) if site >= built);
    if fresh {
        eprintln!("xtask: {} build: the site is up to date", build.name);
    } else {
        bindgen(&kept, &pkg)?;
        if build.shrink {
            // The page works unshrunk: a missing wasm-opt (no npm) costs size, not the site.
            if let Err(e) = shrink(&bg, target) {
                eprintln!("xtask: {} build not shrunk: {e}", build.name);
            }
        }
    }
    report_size(build.name, &bytes, &bg)
}

/// The targets for what the browser loads first (issue 18): raw and gzip bytes.
const TARGET_RAW_BYTES: u64 = 4_000_000;
const TARGET_GZIP_BYTES: u64 = 1_500_000;

/// Prints the size of `name`'s wasm in the site (`site_wasm`), raw and gzip -9, against the
/// targets, and the breakdown of cargo's output (`built`, with its name section) by section
/// and crate; returns the breakdown as a `wasm-size.json` entry.
fn report_size(name: &str, built: &[u8], site_wasm: &Path) -> Result<String, String> {
    let raw = std::fs::metadata(site_wasm)
        .map_err(|e| format!("{}: {e}", site_wasm.display()))?
        .len();
    let gzip = gzip_size(site_wasm);
    let mb = |b: u64| b as f64 / 1e6;
    eprintln!(
        "xtask: {name} build: site wasm {:.2} MB raw (target {:.1}), {} gzip -9 (target {:.1})",
        mb(raw),
        mb(TARGET_RAW_BYTES),
        gzip.map_or("?".to_string(), |g| format!("{:.2} MB", mb(g))),
        mb(TARGET_GZIP_BYTES)
    );
    let b = crate::wasm_size::breakdown(built)?;
    let section = |k: &str| b.sections.get(k).copied().unwrap_or(0) as f64 / 1e3;
    eprintln!(
        "xtask: {name} build: cargo's wasm {:.0} kB: code {:.0} kB, data {:.0} kB, names {:.0} kB; code by crate:",
        b.total as f64 / 1e3,
        section("code"),
        section("data"),
        section("name")
    );
    for (krate, n) in b.largest_crates(16) {
        eprintln!("  {:>8.1} kB  {krate}", n as f64 / 1e3);
    }
    let entry = b.to_json(&[
        ("site_wasm_bytes", Some(raw)),
        ("site_wasm_gzip_bytes", gzip),
    ]);
    Ok(format!("\"{name}\": {entry}"))
}

/// Bytes of `path` compressed by `gzip -9` (what a static host serves with compression on);
/// `None` without gzip.
fn gzip_size(path: &Path) -> Option<u64> {
    let out = std::process::Command::new("gzip")
        .args(["-9", "-c"])
        .arg(path)
        .output()
        .ok()?;
    out.status.success().then_some(out.stdout.len() as u64)
}

/// The files of the site, relative to its folder: nothing else is left in it.
pub const SITE_FILES: [&str; 6] = [
    "index.html",
    "hash.html",
    "pkg/aaubot_web.js",
    "pkg/aaubot_web_bg.wasm",
    "pkg/webgpu/aaubot_web.js",
    "pkg/webgpu/aaubot_web_bg.wasm",
];

/// Removes from the site folder anything that is not one of [`SITE_FILES`] (an earlier build's
/// leftovers), so the folder can be copied to a static host as it is.
fn remove_strays(site: &Path) -> Result<(), String> {
    // The site's folders below its root are the builds' (`pkg`, `pkg/webgpu`).
    let dirs = core::iter::once(site.to_path_buf()).chain(BUILDS.iter().map(|b| site.join(b.dir)));
    for dir in dirs {
        let entries = std::fs::read_dir(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        for e in entries.flatten() {
            let rel = e
                .path()
                .strip_prefix(site)
                .map(|r| r.to_string_lossy().replace('\\', "/"))
                .unwrap_or_default();
            let is_build_dir = BUILDS.iter().any(|b| b.dir == rel);
            if is_build_dir || SITE_FILES.contains(&rel.as_str()) {
                continue;
            }
            let p = e.path();
            let removed = if p.is_dir() {
                std::fs::remove_dir_all(&p)
            } else {
                std::fs::remove_file(&p)
            };
            removed.map_err(|err| format!("{}: {err}", p.display()))?;
        }
    }
    Ok(())
}

/// wasm-bindgen's JS glue and the module into `pkg`.
fn bindgen(wasm: &Path, pkg: &Path) -> Result<(), String> {
    run(
        "wasm-bindgen",
        &[
            "--target",
            "web",
            "--no-typescript",
            // The `web` profile keeps the names for the size breakdown; the site needs none.
            "--remove-name-section",
            "--remove-producers-section",
            // The kept copy's file name says which build it is; the site's names do not.
            "--out-name",
            "aaubot_web",
            "--out-dir",
            &pkg.to_string_lossy(),
            &wasm.to_string_lossy(),
        ],
    )
}

/// The binaryen release `cargo xtask web` installs when no usable native wasm-opt is there:
/// binaryen.js from npm (binaryen compiled to wasm, run by node; the registry is reachable
/// where GitHub's release binaries are not).
const BINARYEN_NPM: &str = "binaryen@132.0.0";

/// Debian 12's binaryen (108) breaks wasm-bindgen's externref table even when told about
/// reference types (the browser then refuses the module): only 116 and later are used.
const WASM_OPT_MIN_VERSION: u32 = 116;

/// How to call wasm-opt: the program and the arguments before wasm-opt's own.
struct WasmOpt {
    program: String,
    prefix: Vec<String>,
    version: u32,
}

/// A native wasm-opt of [`WASM_OPT_MIN_VERSION`] or later on the PATH, else binaryen.js
/// (installed under `target/tools/binaryen` with npm, once, about 2 s and 104 MB).
fn wasm_opt(target: &Path) -> Result<WasmOpt, String> {
    let version_of = |v: String| {
        v.split_whitespace()
            .find_map(|w| w.parse::<u32>().ok())
            .unwrap_or(0)
    };
    if let Some(v) = output("wasm-opt", &["--version"]).map(version_of) {
        if v >= WASM_OPT_MIN_VERSION {
            return Ok(WasmOpt {
                program: "wasm-opt".into(),
                prefix: Vec::new(),
                version: v,
            });
        }
        eprintln!(
            "xtask: the native wasm-opt {v} is too old (needs {WASM_OPT_MIN_VERSION}+): using {BINARYEN_NPM}"
        );
    }
    let dir = target.join("tools").join("binaryen");
    let script = dir.join("node_modules/binaryen/bin/wasm-opt");
    let script_s = script.to_string_lossy().into_owned();
    if !script.is_file() {
        if output("npm", &["--version"]).is_none() {
            crate::apt_install(&["npm"])
                .map_err(|e| format!("wasm-opt needs npm to install {BINARYEN_NPM}: {e}"))?;
        }
        eprintln!(
            "xtask: installing {BINARYEN_NPM} into {} (once)",
            dir.display()
        );
        std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        let dir_s = dir.to_string_lossy().into_owned();
        run(
            "npm",
            &[
                "install",
                "--no-audit",
                "--no-fund",
                "--prefix",
                &dir_s,
                BINARYEN_NPM,
            ],
        )?;
    }
    let version = output("node", &[&script_s, "--version"])
        .map(version_of)
        .ok_or_else(|| format!("{script_s} does not run (node missing?)"))?;
    Ok(WasmOpt {
        program: "node".into(),
        prefix: vec![script_s],
        version,
    })
}

/// `wasm-opt -Os --converge` on the site's module `bg`, through a temporary file renamed over it (a
/// failed run leaves the module as it was, never half written).
fn shrink(bg: &Path, target: &Path) -> Result<(), String> {
    let opt = wasm_opt(target)?;
    let bg_s = bg.to_string_lossy().into_owned();
    let out = bg.with_extension("opt.wasm");
    let out_s = out.to_string_lossy().into_owned();
    let mut args: Vec<&str> = opt.prefix.iter().map(String::as_str).collect();
    // Rust's wasm32 target emits reference types and bulk memory: wasm-opt must be told, or
    // it rewrites the function table into something the browser refuses.
    // -Os to a fixed point rather than -Oz: 1 % larger raw but 0.3 % smaller gzip, which is
    // the target with less room (docs/web.md, Size).
    args.extend_from_slice(&[
        "-Os",
        "--converge",
        "--enable-reference-types",
        "--enable-bulk-memory",
        "--enable-nontrapping-float-to-int",
        "--enable-sign-ext",
        "--enable-mutable-globals",
        "--enable-multivalue",
        // .cargo/config.toml builds the page with simd128.
        "--enable-simd",
        "-o",
        &out_s,
        &bg_s,
    ]);
    eprintln!("xtask: wasm-opt {} (about two minutes)", opt.version);
    let result = run(&opt.program, &args)
        .and_then(|()| std::fs::rename(&out, bg).map_err(|e| format!("{out_s}: {e}")));
    let _ = std::fs::remove_file(&out);
    result
}

/// Serves `site` on 127.0.0.1:`port` until interrupted.
fn serve(site: &Path, port: u16) -> Result<(), String> {
    let listener = TcpListener::bind(("127.0.0.1", port))
        .map_err(|e| format!("cannot listen on 127.0.0.1:{port}: {e} (try --port)"))?;
    println!(
        "serving {} at http://127.0.0.1:{port}/ (Ctrl-C stops)",
        site.display()
    );
    answer(site, &listener);
    Ok(())
}

/// Serves `site` on a free port of 127.0.0.1 from a background thread (for the browser test);
/// returns its URL.
pub fn serve_in_background(site: &Path) -> Result<String, String> {
    let listener =
        TcpListener::bind(("127.0.0.1", 0)).map_err(|e| format!("cannot listen: {e}"))?;
    let port = listener.local_addr().map_err(|e| e.to_string())?.port();
    let site = site.to_path_buf();
    std::thread::spawn(move || answer(&site, &listener));
    Ok(format!("http://127.0.0.1:{port}/"))
}

fn answer(site: &Path, listener: &TcpListener) {
    for stream in listener.incoming().flatten() {
        if let Err(e) = respond(site, stream) {
            eprintln!("xtask: request failed: {e}");
        }
    }
}

/// Answers one GET request with a file of `site` (no directory traversal).
fn respond(site: &Path, mut stream: TcpStream) -> std::io::Result<()> {
    let mut line = String::new();
    BufReader::new(&stream).read_line(&mut line)?;
    let path = line.split_whitespace().nth(1).unwrap_or("/");
    let path = path.split(['?', '#']).next().unwrap_or("/");
    let rel = if path == "/" {
        "index.html"
    } else {
        path.trim_start_matches('/')
    };
    let file = (!rel.split('/').any(|part| part == ".." || part.is_empty()))
        .then(|| site.join(rel))
        .filter(|p| p.is_file());
    let (status, kind, body) = match file {
        Some(p) => (
            "200 OK",
            content_type(&p),
            std::fs::read(&p).unwrap_or_default(),
        ),
        None => ("404 Not Found", "text/plain", b"not found".to_vec()),
    };
    write!(
        stream,
        "HTTP/1.1 {status}\r\nContent-Type: {kind}\r\nContent-Length: {}\r\nCache-Control: no-cache\r\nConnection: close\r\n\r\n",
        body.len()
    )?;
    stream.write_all(&body)
}

fn content_type(p: &Path) -> &'static str {
    match p.extension().and_then(|e| e.to_str()) {
        Some("html") => "text/html; charset=utf-8",
        Some("js") => "text/javascript",
        Some("wasm") => "application/wasm",
        Some("json") => "application/json",
        Some("png") => "image/png",
        _ => "application/octet-stream",
    }
}
