//! The web page in Debian's headless Chromium (WebGL2 on SwiftShader), driven over WebDriver:
//! it loads without console errors, the canvas shows the robot, simulated time advances and the
//! phase changes, a real pointer drag on a gain slider changes the parameter and the run, JSON
//! export / import and the URL hash restore the configuration, invalid JSON is refused, and the
//! wasm state hash equals the native one. Prints the page's figures (time to first frame, frame
//! rate, real-time factor).
//!
//! Needs the built site served on `AAUBOT_WEB_URL` and `chromium` + `chromedriver`: `cargo
//! xtask test` provides all three and runs it (`--ignored` here keeps a plain `cargo test` from
//! needing a browser).

use fantoccini::actions::{InputSource, MOUSE_BUTTON_LEFT, MouseActions, PointerAction};
use fantoccini::{Client, ClientBuilder};
use serde_json::{Value, json};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// Chromium's flags for a closed network (shared/docs/ENVIRONMENT.md).
const CHROMIUM_FLAGS: [&str; 9] = [
    "--headless",
    "--no-sandbox",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--window-size=1280,800",
    "--disable-dev-shm-usage",
];

/// ... and for software WebGL2 (SwiftShader; no WebGPU).
const WEBGL2_FLAGS: [&str; 2] = ["--disable-gpu", "--enable-unsafe-swiftshader"];

/// ... and for software WebGPU (SwiftShader's Vulkan; `--disable-gpu` would blank the canvas).
const WEBGPU_FLAGS: [&str; 5] = [
    "--enable-unsafe-webgpu",
    "--enable-unsafe-swiftshader",
    "--use-angle=swiftshader",
    "--enable-features=Vulkan",
    "--use-vulkan=swiftshader",
];

/// The gain the test drags: the balance controller's Kp in y (Section 6.4).
const SLIDER: &str = "control/balance/kp_rad_per_m/1";

/// chromedriver on a free port, killed when dropped.
struct Driver {
    child: Child,
    port: u16,
}

impl Drop for Driver {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
        // A test that panicked never closed its session, and Chromium outlives its driver:
        // end the browsers of this test process (their profile is `profile-<our pid>`), or
        // their GPU processes keep the cores busy for the next run. Best effort: no pkill, no
        // cleanup.
        let _ = Command::new("pkill")
            .args([
                "-f",
                &format!("user-data-dir=.*profile-{}", std::process::id()),
            ])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .status();
    }
}

fn start_driver() -> Driver {
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .expect("a free port");
    let child = Command::new("chromedriver")
        .arg(format!("--port={port}"))
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("chromedriver on PATH (Debian package chromium-driver)");
    let t = Instant::now();
    while std::net::TcpStream::connect(("127.0.0.1", port)).is_err() {
        assert!(
            t.elapsed() < Duration::from_secs(20),
            "chromedriver did not start"
        );
        std::thread::sleep(Duration::from_millis(100));
    }
    Driver { child, port }
}

async fn browser(driver: &Driver, profile: &std::path::Path, graphics: &[&str]) -> Client {
    let mut args: Vec<String> = CHROMIUM_FLAGS
        .iter()
        .chain(graphics)
        .map(|s| s.to_string())
        .collect();
    args.push(format!("--user-data-dir={}", profile.display()));
    let mut caps = serde_json::Map::new();
    caps.insert(
        "goog:chromeOptions".into(),
        json!({ "binary": chromium_binary(), "args": args }),
    );
    let connector = hyper_util::client::legacy::connect::HttpConnector::new();
    ClientBuilder::new(connector)
        .capabilities(caps)
        .connect(&format!("http://127.0.0.1:{}", driver.port))
        .await
        .expect("a Chromium session")
}

fn chromium_binary() -> String {
    ["/usr/bin/chromium", "/usr/bin/chromium-browser"]
        .iter()
        .find(|p| std::path::Path::new(p).exists())
        .map_or_else(|| "chromium".to_string(), |p| p.to_string())
}

/// Runs `body` (a JS function body) and returns its value; JS exceptions come back as
/// `{"error": message}`.
async fn js(c: &Client, body: &str) -> Value {
    let script = format!(
        "try {{ return (function() {{ {body} }})(); }} catch (e) {{ return {{ error: String(e) }}; }}"
    );
    c.execute(&script, vec![]).await.expect("script ran")
}

async fn state(c: &Client) -> Value {
    let text = js(c, "return aaubot.state();").await;
    serde_json::from_str(text.as_str().unwrap_or("null")).unwrap_or(Value::Null)
}

async fn get_param(c: &Client, key: &str) -> Value {
    let text = js(c, &format!("return aaubot.getParam({key:?});")).await;
    serde_json::from_str(text.as_str().unwrap_or("null")).unwrap_or(Value::Null)
}

async fn set_param(c: &Client, key: &str, value: &str) -> Value {
    js(
        c,
        &format!("aaubot.setParam({key:?}, {value:?}); return 'ok';"),
    )
    .await
}

/// Polls `state()` until `done` holds, at most `limit`.
async fn wait_for(c: &Client, limit: Duration, what: &str, done: impl Fn(&Value) -> bool) -> Value {
    let t = Instant::now();
    loop {
        let s = state(c).await;
        if done(&s) {
            return s;
        }
        if t.elapsed() >= limit {
            // What the page said is the likeliest explanation.
            let errors = js(c, "return window.aaubotErrors;").await;
            panic!("timed out waiting for {what}; state {s}; page errors {errors}");
        }
        tokio::time::sleep(Duration::from_millis(200)).await;
    }
}

/// Opens `url` and waits until the app has drawn some frames.
async fn open(c: &Client, url: &str) -> Value {
    // Through a blank page: a URL that differs only in its hash would not reload the app.
    c.goto("about:blank").await.expect("blank page");
    c.goto(url).await.expect("page loads");
    let s = wait_for(c, Duration::from_secs(120), "the first frames", |s| {
        s["frames"].as_u64().unwrap_or(0) >= 3
    })
    .await;
    let errors = js(c, "return window.aaubotErrors;").await;
    assert_eq!(errors, json!([]), "console errors on load");
    s
}

/// Leg-coloured pixels (right leg green, left leg blue, as the renderer's palette) in the left
/// half of the screenshot, where the 3-D view is; and the screenshot's size.
fn robot_pixels(png_bytes: &[u8]) -> (usize, u32, u32) {
    let (n, w, h) = robot_pixels_in(png_bytes, (0.0, 0.5), (0.0, 1.0));
    (n, w, h)
}

/// Leg-coloured pixels in the rectangle `x.0..x.1` x `y.0..y.1` (fractions of the
/// screenshot's size), and the screenshot's width and height.
fn robot_pixels_in(png_bytes: &[u8], x: (f64, f64), y: (f64, f64)) -> (usize, u32, u32) {
    let decoder = png::Decoder::new(std::io::Cursor::new(png_bytes));
    let mut r = decoder.read_info().expect("a PNG");
    let mut buf = vec![0; r.output_buffer_size().expect("size")];
    let info = r.next_frame(&mut buf).expect("a frame");
    let (w, h) = (info.width as f64, info.height as f64);
    let channels = info.color_type.samples();
    let (xs, ys) = (
        (x.0 * w) as usize..(x.1 * w) as usize,
        (y.0 * h) as usize..(y.1 * h) as usize,
    );
    let n = ys
        .flat_map(|row| {
            xs.clone()
                .map(move |col| channels * (row * w as usize + col))
        })
        .filter(|&i| {
            let (r, g, b) = (
                i32::from(buf[i]),
                i32::from(buf[i + 1]),
                i32::from(buf[i + 2]),
            );
            (g > r + 40 && g > b + 20) || (b > r + 60 && b > g + 30)
        })
        .count();
    (n, info.width, info.height)
}

/// The right arm as the 3-D view draws it from the robot's right (the side camera; green, the
/// renderer's right side, in front of the torso): of the green regions in the left `view`
/// fraction of the screenshot (4-connected, at least a tenth of the largest one's pixels, so
/// green text of the panel does not count) the one whose top is highest, as (its extent: the
/// larger side of its bounding box; its thickness: twice its area over its boundary, the
/// width of a long limb, half the side of a square) in pixels. The right leg is the other
/// large green region, below the pelvis.
fn right_arm_extent(png_bytes: &[u8], view: f64) -> Option<(usize, f64)> {
    let decoder = png::Decoder::new(std::io::Cursor::new(png_bytes));
    let mut r = decoder.read_info().ok()?;
    let mut buf = vec![0; r.output_buffer_size()?];
    let info = r.next_frame(&mut buf).ok()?;
    let channels = info.color_type.samples();
    let (w, h) = ((view * info.width as f64) as usize, info.height as usize);
    let stride = info.width as usize;
    let green = |p: usize| {
        let i = channels * ((p / w) * stride + p % w);
        let (r, g, b) = (
            i32::from(buf[i]),
            i32::from(buf[i + 1]),
            i32::from(buf[i + 2]),
        );
        g > r + 40 && g > b + 20
    };
    // (top, pixels, boundary pixels, extent) of each region.
    let mut regions: Vec<(usize, usize, usize, usize)> = Vec::new();
    let mut seen = vec![false; w * h];
    for start in 0..w * h {
        if seen[start] || !green(start) {
            continue;
        }
        seen[start] = true;
        let mut stack = vec![start];
        let (mut count, mut boundary) = (0usize, 0usize);
        let (mut top, mut bottom, mut left, mut right) = (h, 0usize, w, 0usize);
        while let Some(p) = stack.pop() {
            let (x, y) = (p % w, p / w);
            count += 1;
            (top, bottom) = (top.min(y), bottom.max(y));
            (left, right) = (left.min(x), right.max(x));
            let neighbours = [
                (x > 0).then(|| p - 1),
                (x + 1 < w).then(|| p + 1),
                (y > 0).then(|| p - w),
                (y + 1 < h).then(|| p + w),
            ];
            let mut on_edge = false;
            for q in neighbours {
                match q {
                    Some(q) if green(q) => {
                        if !seen[q] {
                            seen[q] = true;
                            stack.push(q);
                        }
                    }
                    _ => on_edge = true,
                }
            }
            boundary += usize::from(on_edge);
        }
        let extent = (bottom - top + 1).max(right - left + 1);
        regions.push((top, count, boundary, extent));
    }
    let largest = regions.iter().map(|r| r.1).max()?;
    regions
        .into_iter()
        .filter(|r| r.1 >= 20 && 10 * r.1 >= largest)
        .min_by_key(|r| r.0)
        .map(|(_, count, boundary, extent)| (extent, 2.0 * count as f64 / boundary as f64))
}

/// Grows the window until the page itself is `width` x `height` CSS pixels (the window's size
/// includes what the browser draws around the page), waits for the page to settle and returns
/// the viewport it got.
async fn set_page_size(c: &Client, width: u32, height: u32) -> Value {
    c.set_window_size(width, height).await.expect("window");
    let inner = js(c, "return [innerWidth, innerHeight];").await;
    let extra = |i: usize, want: u32| {
        (f64::from(want) - inner[i].as_f64().unwrap_or(f64::from(want))).max(0.0) as u32
    };
    c.set_window_size(width + extra(0, width), height + extra(1, height))
        .await
        .expect("window");
    tokio::time::sleep(Duration::from_secs(3)).await;
    js(c, "return [innerWidth, innerHeight];").await
}

/// The page's frame rate over 3 s with the page itself `width` x `height` CSS pixels, and the
/// viewport it got; the window's size is restored after.
async fn frame_rate_at(c: &Client, width: u32, height: u32) -> (f64, Value) {
    let (w0, h0) = c.get_window_size().await.expect("window size");
    let viewport = set_page_size(c, width, height).await;
    let rate = state(c).await["frame_rate_hz"].as_f64().unwrap_or(0.0);
    c.set_window_size(w0 as u32, h0 as u32)
        .await
        .expect("window restored");
    tokio::time::sleep(Duration::from_secs(1)).await;
    (rate, viewport)
}

/// A phone held upright (390x844): the controls fold into a drawer whose handle is at the
/// bottom, the 3-D view above it shows the robot, and opening the drawer keeps the view.
async fn portrait_check(c: &Client, out_dir: &std::path::Path) -> Value {
    let (w0, h0) = c.get_window_size().await.expect("window size");
    let viewport = set_page_size(c, 390, 844).await;
    let closed = state(c).await;
    assert_eq!(closed["drawer_open"], json!(false), "{closed}");
    let shot = c.screenshot().await.expect("screenshot");
    std::fs::write(out_dir.join("portrait.png"), &shot).expect("screenshot written");
    let (in_view, _, _) = robot_pixels_in(&shot, (0.0, 1.0), (0.05, 0.9));
    assert!(
        in_view > 300,
        "the 3-D view shows the robot in portrait: {in_view} px"
    );
    let rect: Value = serde_json::from_str(
        js(c, "return aaubot.widgetRect('drawer');")
            .await
            .as_str()
            .expect("the drawer handle is drawn"),
    )
    .expect("rect JSON");
    let inner_h = viewport[1].as_f64().unwrap_or(844.0);
    let handle_y = rect["y"].as_f64().unwrap_or(0.0);
    assert!(
        handle_y > 0.85 * inner_h,
        "the drawer's handle is at the bottom: {rect}"
    );
    // Nothing of the page covers the handle (the share buttons move above the canvas).
    let (cx, cy) = (
        rect["x"].as_f64().unwrap_or(0.0) + 0.5 * rect["width"].as_f64().unwrap_or(0.0),
        handle_y + 0.5 * rect["height"].as_f64().unwrap_or(0.0),
    );
    let on_top = js(
        c,
        &format!("return document.elementFromPoint({cx}, {cy}).id;"),
    )
    .await;
    assert_eq!(on_top, json!("aaubot"), "the drawer handle is not covered");
    // Open it with a real click: the panels come up, the view keeps the upper part.
    let (x, y) = (
        rect["x"].as_f64().unwrap_or(0.0) + 0.5 * rect["width"].as_f64().unwrap_or(0.0),
        handle_y + 0.5 * rect["height"].as_f64().unwrap_or(0.0),
    );
    let actions = MouseActions::new("mouse".to_string())
        .then(PointerAction::MoveTo {
            duration: None,
            x: x.round(),
            y: y.round(),
        })
        .then(PointerAction::Down {
            button: MOUSE_BUTTON_LEFT,
        })
        .then(PointerAction::Up {
            button: MOUSE_BUTTON_LEFT,
        });
    c.perform_actions(actions).await.expect("click the handle");
    let open = wait_for(c, Duration::from_secs(20), "the drawer to open", |s| {
        s["drawer_open"] == json!(true)
    })
    .await;
    tokio::time::sleep(Duration::from_secs(2)).await;
    let shot = c.screenshot().await.expect("screenshot");
    std::fs::write(out_dir.join("portrait-drawer.png"), &shot).expect("screenshot written");
    let (above, _, _) = robot_pixels_in(&shot, (0.0, 1.0), (0.05, 0.45));
    assert!(
        above > 100,
        "the view above the open drawer shows the robot: {above} px"
    );
    c.set_window_size(w0 as u32, h0 as u32)
        .await
        .expect("window back");
    json!({
        "viewport": viewport,
        "robot_px_closed": in_view,
        "robot_px_drawer_open": above,
        "drawer_open_after_click": open["drawer_open"],
    })
}

/// The page's gait analysis (issue 19): started from JS on the default scenario, stepped until
/// done, its report the native app's to the last digit, its C3D a C3D file, and the download
/// buttons shown once it is done.
async fn gait_analysis_check(c: &Client, url: &str) -> Value {
    // A fresh page: the defaults (the test tuned the gains before).
    open(c, url).await;
    let hidden = "return document.getElementById('download-c3d').hidden;";
    assert_eq!(
        js(c, hidden).await,
        json!(true),
        "no C3D button before an analysis"
    );
    let before = js(c, "return aaubot.gaitC3d();").await;
    assert!(
        before["error"]
            .as_str()
            .unwrap_or("")
            .contains("no gait analysis"),
        "{before}"
    );
    let started = Instant::now();
    js(c, "aaubot.startGaitAnalysis(); return null;").await;
    let mut status = Value::Null;
    while started.elapsed() < Duration::from_secs(300) {
        status = js(
            c,
            "aaubot.advanceGaitAnalysis(2000); return JSON.parse(aaubot.gaitAnalysis());",
        )
        .await;
        if status["state"] != "walking" {
            break;
        }
    }
    let wall_s = started.elapsed().as_secs_f64();
    assert_eq!(status["state"], "done", "{status}");
    let report: Value = serde_json::from_str(
        js(c, "return aaubot.gaitReportJson();")
            .await
            .as_str()
            .expect("report text"),
    )
    .expect("report JSON");
    let native = {
        let mut app = aaubot_viewer::app::App::with_config(
            aaubot_core::config::Config::for_scenario("ideal"),
        );
        app.start_gait_analysis();
        while app.gait_analysis().is_some_and(|j| j.state() == "walking") {
            app.advance_gait_analysis(1.0);
        }
        let files = app
            .gait_analysis()
            .and_then(|j| j.files())
            .expect("native analysis");
        serde_json::from_str::<Value>(&files.json).unwrap()
    };
    // The plant runs bit for bit the same (the state hash above); the report's angles go
    // through the platform's atan2 / asin, whose last bits differ between wasm and native.
    if let Some(at) = differs(&report, &native, "") {
        panic!("the page's gait report is not the native app's: {at}");
    }
    let c3d = js(
        c,
        "const b = aaubot.gaitC3d(); return [b.length, b[1], b[2] | (b[3] << 8)];",
    )
    .await;
    assert_eq!(c3d[1], json!(0x50), "the C3D key byte: {c3d}");
    assert_eq!(c3d[2], json!(16), "16 markers: {c3d}");
    let html = js(c, "return aaubot.gaitReportHtml().length;").await;
    assert!(html.as_u64().unwrap_or(0) > 10_000, "{html}");
    // The page polls the analysis every second to show its download buttons.
    tokio::time::sleep(Duration::from_millis(1500)).await;
    assert_eq!(js(c, hidden).await, json!(false), "the C3D button is shown");
    json!({
        "wall_s": wall_s,
        "c3d_bytes": c3d[0],
        "speed_mps": report["speed_mps"],
    })
}

/// Where two JSON values differ beyond 1e-9 (relative, numbers) or at all (the rest).
fn differs(a: &Value, b: &Value, at: &str) -> Option<String> {
    match (a, b) {
        (Value::Number(x), Value::Number(y)) => {
            let (x, y) = (
                x.as_f64().unwrap_or(f64::NAN),
                y.as_f64().unwrap_or(f64::NAN),
            );
            let ok = (x - y).abs() <= 1e-9 * x.abs().max(y.abs()).max(1.0);
            (!ok).then(|| format!("{at}: {x} against {y}"))
        }
        (Value::Array(x), Value::Array(y)) if x.len() == y.len() => x
            .iter()
            .zip(y)
            .enumerate()
            .find_map(|(i, (x, y))| differs(x, y, &format!("{at}/{i}"))),
        (Value::Object(x), Value::Object(y)) if x.len() == y.len() => {
            x.iter().find_map(|(k, v)| match y.get(k) {
                Some(w) => differs(v, w, &format!("{at}/{k}")),
                None => Some(format!("{at}/{k}: missing")),
            })
        }
        _ => (a != b).then(|| format!("{at}: {a} against {b}")),
    }
}

fn native_hash(seconds: &str) -> String {
    native_hash_of(&["run", "--scenario", "ideal", "--seconds", seconds, "--hash"])
}

/// The state hash `aaubot ARGV` prints.
fn native_hash_of(args: &[&str]) -> String {
    let argv: Vec<String> = args.iter().map(|s| s.to_string()).collect();
    let (mut out, mut err) = (Vec::new(), Vec::new());
    let code = aaubot_native::run(&argv, &mut out, &mut err);
    assert_eq!(code, 0, "{}", String::from_utf8_lossy(&err));
    // The report ends with `state hash <16 hex digits>`.
    let text = String::from_utf8_lossy(&out).into_owned();
    text.lines()
        .find_map(|l| l.strip_prefix("state hash "))
        .unwrap_or_else(|| panic!("no state hash in {text}"))
        .trim()
        .to_string()
}

/// Bytes of `path` through `gzip -9` (what a static host serves compressed; the same figure
/// `cargo xtask web` prints).
fn gzip_bytes(path: &std::path::Path) -> u64 {
    let out = std::process::Command::new("gzip")
        .args(["-9", "-c"])
        .arg(path)
        .output()
        .expect("gzip runs");
    assert!(out.status.success(), "gzip -9 {}", path.display());
    out.stdout.len() as u64
}

#[test]
#[ignore = "needs the built site and Chromium: `cargo xtask test` runs it"]
fn the_page_runs_the_app_in_headless_chromium() {
    let url = std::env::var("AAUBOT_WEB_URL").expect("AAUBOT_WEB_URL (set by cargo xtask test)");
    // The site folder holds the site alone (a static host gets exactly these files).
    if let Some(site) = std::env::var_os("AAUBOT_WEB_SITE") {
        let site = std::path::PathBuf::from(site);
        let mut files = Vec::new();
        let mut stack = vec![site.clone()];
        while let Some(d) = stack.pop() {
            for e in std::fs::read_dir(&d).expect("site folder").flatten() {
                if e.path().is_dir() {
                    stack.push(e.path());
                } else {
                    let rel = e
                        .path()
                        .strip_prefix(&site)
                        .unwrap()
                        .to_string_lossy()
                        .replace('\\', "/");
                    files.push(rel);
                }
            }
        }
        files.sort();
        assert_eq!(
            files,
            [
                "hash.html",
                "index.html",
                "pkg/aaubot_web.js",
                "pkg/aaubot_web_bg.wasm",
                "pkg/webgpu/aaubot_web.js",
                "pkg/webgpu/aaubot_web_bg.wasm"
            ],
            "only site files in {}",
            site.display()
        );
        let size = |rel: &str| std::fs::metadata(site.join(rel)).map_or(0, |m| m.len());
        // Issue 18's size targets for what a browser loads first (docs/web.md, Size), for both
        // builds: WebGL2 through glow (no wgpu: naga, wgpu-core and wgpu-hal were 2.4 MB of the
        // earlier WebGPU-and-WebGL2 build) and WebGPU through wgpu.
        for (name, rel) in [
            ("WebGL2", "pkg/aaubot_web_bg.wasm"),
            ("WebGPU", "pkg/webgpu/aaubot_web_bg.wasm"),
        ] {
            let raw = size(rel);
            let gzip = gzip_bytes(&site.join(rel));
            println!(
                "wasm: {name} build {raw} B raw, {gzip} B gzip -9 (targets 4 000 000 / 1 500 000 B)"
            );
            assert!(
                raw > 1_000_000,
                "the {name} build is {raw} B: not a whole app"
            );
            assert!(
                raw <= 4_000_000,
                "the {name} build is {raw} B raw, over the 4 000 000 B target"
            );
            assert!(
                gzip <= 1_500_000,
                "the {name} build is {gzip} B gzip -9, over the 1 500 000 B target"
            );
        }
        // Each build carries its own renderer only (cargo's code by crate, from the name
        // section, in the breakdown `cargo xtask web` writes): a feature leaking `wgpu/webgl`
        // or glow into the other build would bring the other back.
        let breakdown: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(site.join("../wasm-size.json"))
                .expect("target/wasm-size.json"),
        )
        .expect("wasm-size.json is JSON");
        let crates_of = |build: &str| -> Vec<String> {
            breakdown[build]["code_by_crate"]
                .as_object()
                .map(|o| o.keys().cloned().collect())
                .unwrap_or_default()
        };
        let (webgl, webgpu) = (crates_of("webgl"), crates_of("webgpu"));
        assert!(
            webgl.iter().any(|c| c == "glow"),
            "the WebGL2 build draws with glow: {webgl:?}"
        );
        for absent in ["wgpu", "wgpu_core", "wgpu_hal", "naga"] {
            assert!(
                !webgl.iter().any(|c| c == absent),
                "no {absent} in the WebGL2 build: {webgl:?}"
            );
        }
        assert!(
            webgpu.iter().any(|c| c == "wgpu"),
            "the WebGPU build draws with wgpu: {webgpu:?}"
        );
        for absent in ["glow", "egui_glow", "naga", "wgpu_core", "wgpu_hal"] {
            assert!(
                !webgpu.iter().any(|c| c == absent),
                "no {absent} in the WebGPU build: {webgpu:?}"
            );
        }
    }
    let out_dir = std::env::var_os("AAUBOT_BROWSER_OUT")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| std::env::temp_dir().join("aaubot-browser"));
    std::fs::create_dir_all(&out_dir).expect("output folder");
    let profile = tempfile_dir(&out_dir);
    let driver = start_driver();
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .expect("a runtime");
    let figures = rt.block_on(async {
        let c = browser(&driver, &profile, &WEBGL2_FLAGS).await;
        let figures = exercise(&c, &url, &out_dir).await;
        c.close().await.expect("session closed");
        figures
    });
    println!("browser figures: {figures}");
    std::fs::write(out_dir.join("figures.json"), figures.to_string()).expect("figures written");
}

#[test]
#[ignore = "needs the built site and Chromium: `cargo xtask test` runs it"]
fn the_page_uses_webgpu_where_the_browser_has_it() {
    let url = std::env::var("AAUBOT_WEB_URL").expect("AAUBOT_WEB_URL (set by cargo xtask test)");
    let out_dir = std::env::var_os("AAUBOT_BROWSER_OUT")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| std::env::temp_dir().join("aaubot-browser"));
    std::fs::create_dir_all(&out_dir).expect("output folder");
    let profile = tempfile_dir(&out_dir.join("webgpu"));
    let driver = start_driver();
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .expect("a runtime");
    rt.block_on(async {
        let c = browser(&driver, &profile, &WEBGPU_FLAGS).await;
        let has_gpu = js(&c, "return !!navigator.gpu;").await;
        let first = open(&c, &url).await;
        let backend = first["backend"].as_str().unwrap_or("").to_string();
        println!("webgpu: navigator.gpu {has_gpu}, backend {backend}");
        assert_eq!(
            has_gpu,
            json!(true),
            "this Chromium offers WebGPU with these flags"
        );
        assert!(
            backend.contains("WebGpu"),
            "WebGPU chosen where offered: {backend}"
        );
        // ... from the WebGPU build, the one without WebGL2 (docs/web.md).
        let loaded = js(
            &c,
            "return performance.getEntriesByType('resource').map(e => e.name);",
        )
        .await;
        let wasm: Vec<&str> = loaded
            .as_array()
            .map(|a| a.iter().filter_map(|n| n.as_str()).collect())
            .unwrap_or_default();
        let wasm: Vec<&str> = wasm.into_iter().filter(|n| n.ends_with(".wasm")).collect();
        assert_eq!(wasm.len(), 1, "one wasm loaded: {wasm:?}");
        assert!(
            wasm[0].ends_with("/pkg/webgpu/aaubot_web_bg.wasm"),
            "the WebGPU build: {wasm:?}"
        );
        assert_eq!(js(&c, "return window.aaubotBuild;").await, json!("webgpu"));
        // Figures for docs/web.md: the first frame and the frame rate playing at 1x here.
        tokio::time::sleep(Duration::from_secs(5)).await;
        let playing = state(&c).await;
        println!(
            "webgpu figures: first frame {} ms, {} frames/s playing at 1x, playing {}",
            first["first_frame_ms"], playing["frame_rate_hz"], playing["playing"]
        );
        let shot = c.screenshot().await.expect("screenshot");
        std::fs::write(out_dir.join("webgpu.png"), &shot).expect("screenshot written");
        let (pixels, _, _) = robot_pixels(&shot);
        assert!(
            pixels > 500,
            "the robot on WebGPU: {pixels} leg-coloured pixels"
        );
        c.close().await.expect("session closed");
    });
}

fn tempfile_dir(root: &std::path::Path) -> std::path::PathBuf {
    let dir = root.join(format!("profile-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("profile folder");
    dir
}

async fn exercise(c: &Client, url: &str, out_dir: &std::path::Path) -> Value {
    // Loads, with no console errors; which backend wgpu chose is in the state.
    let first = open(c, url).await;
    let backend = first["backend"].as_str().unwrap_or("").to_string();
    assert!(!backend.is_empty(), "the backend is reported: {first}");
    // A static site that asks nothing of any other origin.
    let loaded = js(
        c,
        "return [location.origin, performance.getEntriesByType('resource').map(e => e.name)];",
    )
    .await;
    let origin = loaded[0].as_str().unwrap_or("?").to_string();
    let names: Vec<String> = loaded[1]
        .as_array()
        .map(|a| {
            a.iter()
                .filter_map(|n| n.as_str().map(String::from))
                .collect()
        })
        .unwrap_or_default();
    // Without a WebGPU adapter (these flags) the page loads the WebGL2 build, drawn by glow.
    assert!(
        names.iter().any(|n| n.ends_with("/pkg/aaubot_web_bg.wasm")),
        "the WebGL2 build's wasm was loaded: {names:?}"
    );
    assert!(
        backend.starts_with("Gl (glow"),
        "the WebGL2 build draws with glow: {backend}"
    );
    assert!(
        !names.iter().any(|n| n.contains("/pkg/webgpu/")),
        "not the WebGPU build: {names:?}"
    );
    assert_eq!(js(c, "return window.aaubotBuild;").await, json!("webgl"));
    let foreign: Vec<&String> = names
        .iter()
        .filter(|n| !n.starts_with(&origin) && !n.starts_with("data:"))
        .collect();
    assert!(foreign.is_empty(), "requests outside {origin}: {foreign:?}");

    // The page opens on the closed loop, playing, with no click: simulated time advances.
    assert_eq!(
        get_param(c, "scenario").await,
        json!("ideal"),
        "opens on the closed loop"
    );
    assert_eq!(get_param(c, "playing").await, json!(true), "plays at once");
    wait_for(
        c,
        Duration::from_secs(120),
        "time to advance without a click",
        |s| s["time_s"].as_f64().unwrap_or(0.0) > 0.2,
    )
    .await;

    // The closed loop plays: time advances and the support phase changes (double support,
    // then single support on the right foot after the first DSP).
    assert_eq!(set_param(c, "scenario", "ideal").await, "ok");
    assert_eq!(set_param(c, "speed", "8").await, "ok");
    assert_eq!(set_param(c, "playing", "true").await, "ok");
    let start = state(c).await;
    let phase0 = start["phase"].clone();
    let t_play = Instant::now();
    let played = wait_for(
        c,
        Duration::from_secs(180),
        "time to advance and the phase to change",
        |s| s["time_s"].as_f64().unwrap_or(0.0) > 1.0 && s["phase"] != phase0,
    )
    .await;
    let play_wall_s = t_play.elapsed().as_secs_f64();
    assert_eq!(played["fallen"], false, "{played}");
    let frame_rate_8x = played["frame_rate_hz"].as_f64().unwrap_or(0.0);
    // The frame rate at 1x (rendering and UI, little simulation per frame).
    set_param(c, "speed", "1").await;
    let (t0, wall0) = (
        state(c).await["time_s"].as_f64().unwrap_or(0.0),
        Instant::now(),
    );
    tokio::time::sleep(Duration::from_secs(3)).await;
    let at_1x = state(c).await;
    let frame_rate_1x = at_1x["frame_rate_hz"].as_f64().unwrap_or(0.0);
    // Simulated over wall time at 1x: 1 while the page draws at least 4 frames/s (a frame
    // advances the run by at most 0.25 s of wall time). A figure, not a bound: a slow day
    // draws fewer frames.
    let played_at_1x =
        (at_1x["time_s"].as_f64().unwrap_or(0.0) - t0) / wall0.elapsed().as_secs_f64();
    // Issue 18's figure: the page itself at 1280x720, still playing at 1x with the 3-D view and
    // the plots shown (the window above is 1280x800 with 657 pixels of page).
    let (frame_rate_720p, viewport_720p) = frame_rate_at(c, 1280, 720).await;
    // What each layer of the 3-D view costs: the frame rate at 1x with each set alone.
    let mut per_layers = serde_json::Map::new();
    for show in ["inertia", "robot", "robot,shadow"] {
        assert_eq!(set_param(c, "show", show).await, "ok");
        tokio::time::sleep(Duration::from_secs(3)).await;
        let rate = state(c).await["frame_rate_hz"].as_f64().unwrap_or(0.0);
        per_layers.insert(show.to_string(), json!(rate));
    }
    assert_eq!(get_param(c, "show").await, json!("robot,shadow"));

    // The canvas shows the robot.
    let shot = c.screenshot().await.expect("screenshot");
    std::fs::write(out_dir.join("playing.png"), &shot).expect("screenshot written");
    let (pixels, w, h) = robot_pixels(&shot);
    assert!(
        pixels > 500,
        "the 3-D view shows the robot: {pixels} leg-coloured pixels in {w}x{h}"
    );

    // The full-quality drawing a GPU gets (4x multisampling at the view's resolution, the
    // finer meshes; the WebGL2 renderer's multisampled target resolved into its picture), asked
    // for on this software rasteriser: the robot is still drawn, nothing is reported wrong, and
    // the parameter reads back. Its frame rate is a figure.
    assert_eq!(set_param(c, "quality", "full").await, "ok");
    assert_eq!(get_param(c, "quality").await, json!("full"));
    tokio::time::sleep(Duration::from_secs(4)).await;
    let full = state(c).await;
    let full_rate = full["frame_rate_hz"].as_f64().unwrap_or(0.0);
    let shot_full = c.screenshot().await.expect("screenshot");
    std::fs::write(out_dir.join("full-quality.png"), &shot_full).expect("screenshot written");
    let (full_pixels, _, _) = robot_pixels(&shot_full);
    let message = full["message"].as_str().unwrap_or("");
    assert!(
        full_pixels > 500 && !message.contains("3-D view"),
        "full quality draws the robot: {full_pixels} leg-coloured pixels, message {message:?}"
    );
    let refused = set_param(c, "quality", "sharp").await;
    assert!(
        refused["error"]
            .as_str()
            .is_some_and(|e| e.contains("not auto, full or fast")),
        "a bad quality is refused: {refused}"
    );
    assert_eq!(set_param(c, "quality", "auto").await, "ok");

    // The arms are limbs, not Table 5.4's inertia plates (46 cm deep, 42 cm tall, 4.5 cm
    // wide): seen from the side at the start, the right arm's thickness is a small part of its
    // extent (a plate's is about half; from the front a plate is edge-on and reads as thin as
    // a limb, so the check needs the side).
    set_param(c, "playing", "false").await;
    let at = js(c, "return aaubot.seek(0.0);").await;
    assert!(
        at.as_f64().is_some_and(|t| t < 0.05),
        "seek to the start: {at}"
    );
    assert_eq!(set_param(c, "camera", "side").await, "ok");
    assert_eq!(get_param(c, "camera").await, json!("side"));
    tokio::time::sleep(Duration::from_secs(3)).await;
    let side = c.screenshot().await.expect("screenshot");
    std::fs::write(out_dir.join("side.png"), &side).expect("screenshot written");
    let (arm_extent_px, arm_thickness_px) =
        right_arm_extent(&side, 0.5).expect("the right arm is drawn in the side view");
    assert!(
        arm_extent_px >= 20 && arm_thickness_px < 0.3 * arm_extent_px as f64,
        "the right arm from the side: {arm_thickness_px:.1} px thick, {arm_extent_px} px in extent"
    );
    assert_eq!(set_param(c, "camera", "follow").await, "ok");
    set_param(c, "playing", "true").await;

    // A real pointer drag on the Kp y slider changes the gain and the run.
    set_param(c, "playing", "false").await;
    let seek = |t: f64| format!("return aaubot.seek({t});");
    let reached = |v: Value| (v.as_f64().unwrap_or(f64::NAN) - 3.0).abs() < 1e-6;
    assert!(reached(js(c, &seek(3.0)).await));
    let before = state(c).await["compensation_rad"].clone();
    let rect: Value = serde_json::from_str(
        js(c, &format!("return aaubot.widgetRect({SLIDER:?});"))
            .await
            .as_str()
            .expect("the slider is drawn"),
    )
    .expect("rect JSON");
    assert_eq!(rect["visible"], true, "{rect}");
    let (x, y, hgt) = (
        rect["x"].as_f64().unwrap(),
        rect["y"].as_f64().unwrap(),
        rect["height"].as_f64().unwrap(),
    );
    let mid = y + 0.5 * hgt;
    let step = Some(Duration::from_millis(50));
    let drag = MouseActions::new("mouse".into())
        .then(PointerAction::MoveTo {
            duration: step,
            x: (x + 12.0).round(),
            y: mid.round(),
        })
        .then(PointerAction::Down {
            button: MOUSE_BUTTON_LEFT,
        })
        .then(PointerAction::MoveTo {
            duration: step,
            x: (x + 35.0).round(),
            y: mid.round(),
        })
        .then(PointerAction::MoveTo {
            duration: step,
            x: (x + 60.0).round(),
            y: mid.round(),
        })
        .then(PointerAction::Up {
            button: MOUSE_BUTTON_LEFT,
        });
    c.perform_actions(drag).await.expect("pointer drag");
    // Applied on release, in the next frames.
    let t = Instant::now();
    let kp = loop {
        let v = get_param(c, SLIDER).await.as_f64().unwrap_or(f64::NAN);
        if v != 0.5 || t.elapsed() > Duration::from_secs(20) {
            break v;
        }
        tokio::time::sleep(Duration::from_millis(200)).await;
    };
    assert!(
        kp.is_finite() && kp != 0.5 && kp > 0.0 && kp <= 5.0,
        "Kp y after the drag: {kp}"
    );
    assert!(reached(js(c, &seek(3.0)).await));
    let after = state(c).await["compensation_rad"].clone();
    assert_ne!(
        before[1], after[1],
        "the balance compensation at 3 s differs with Kp y {kp}"
    );

    // JSON export -> import restores the configuration.
    let preset = js(c, "return aaubot.presetJson();").await;
    let preset = preset.as_str().expect("preset text").to_string();
    set_param(c, "control/balance/ki_rad_per_m_s/0", "7").await;
    assert_eq!(
        get_param(c, "control/balance/ki_rad_per_m_s/0").await,
        json!(7.0)
    );
    let load = |text: &str| format!("aaubot.loadPreset({text:?}); return 'ok';");
    assert_eq!(js(c, &load(&preset)).await, "ok");
    assert_eq!(
        get_param(c, "control/balance/ki_rad_per_m_s/0").await,
        json!(3.0)
    );
    assert_eq!(get_param(c, SLIDER).await, json!(kp));

    // Invalid JSON and a bad field are refused with a message; nothing changes.
    for (bad, says) in [
        ("{not json", "not a valid preset"),
        (
            r#"{"control": {"balance": {"kp_rad_per_m": "x"}}}"#,
            "control",
        ),
    ] {
        let e = js(c, &load(bad)).await;
        let msg = e["error"].as_str().unwrap_or("");
        assert!(msg.contains(says), "{bad}: {e}");
        let shown = state(c).await["message"].as_str().unwrap_or("").to_string();
        assert!(
            shown.contains("preset refused"),
            "the app shows it: {shown}"
        );
        assert_eq!(js(c, "return aaubot.presetJson();").await, json!(preset));
    }

    // The URL hash reproduces the tuning in a fresh page; a bad hash leaves the defaults.
    let hash = js(c, "return aaubot.shareHash();").await;
    let hash = hash.as_str().expect("hash").to_string();
    open(c, &format!("{url}{hash}")).await;
    assert_eq!(get_param(c, SLIDER).await, json!(kp));
    assert_eq!(get_param(c, "scenario").await, json!("ideal"));
    let bad = open(c, &format!("{url}#%7Bbroken")).await;
    assert_eq!(get_param(c, SLIDER).await, json!(0.5));
    assert!(
        bad["message"]
            .as_str()
            .unwrap_or("")
            .contains("preset refused"),
        "{bad}"
    );

    // The same numbers as native: the state hash after 30 s of the ideal scenario, and the
    // closed loop's speed in wasm.
    let timed = js(
        c,
        "const t0 = performance.now(); const h = aaubot.hashOfRun(30); \
         return [h, performance.now() - t0];",
    )
    .await;
    let wasm_hash = timed[0].as_str().unwrap_or("").to_string();
    let wall_ms = timed[1].as_f64().unwrap_or(f64::NAN);
    assert_eq!(wasm_hash, native_hash("30"), "wasm and native state hashes");
    // A tuning made on the page replays natively: its preset, saved by the page, gives
    // `aaubot run --preset FILE --hash` the page's hash.
    set_param(c, SLIDER, "2").await;
    let tuned = js(c, "return aaubot.presetJson();").await;
    let tuned = tuned.as_str().expect("preset text").to_string();
    let page_hash = js(
        c,
        &format!("return aaubot.hashOfRun(3, {});", json!(tuned.as_str())),
    )
    .await;
    let file = std::env::temp_dir().join(format!("aaubot-page-preset-{}.json", std::process::id()));
    std::fs::write(&file, &tuned).unwrap();
    let replayed = native_hash_of(&[
        "run",
        "--preset",
        file.to_str().unwrap(),
        "--seconds",
        "3",
        "--hash",
    ]);
    let _ = std::fs::remove_file(&file);
    assert_eq!(
        page_hash,
        json!(replayed),
        "the page's preset replayed natively"
    );
    assert_ne!(
        replayed,
        native_hash("3"),
        "the page's tuning changes the run"
    );
    let lab = gait_analysis_check(c, url).await;
    let portrait = portrait_check(c, out_dir).await;
    let errors = js(c, "return window.aaubotErrors;").await;
    assert_eq!(errors, json!([]), "console errors during the test");

    json!({
        "portrait": portrait,
        "gait_analysis": lab,
        "backend": backend,
        "first_frame_ms": first["first_frame_ms"],
        "frame_rate_hz_playing_8x": frame_rate_8x,
        "frame_rate_hz_playing_1x": frame_rate_1x,
        "frame_rate_hz_playing_1x_720p": frame_rate_720p,
        "viewport_720p": viewport_720p,
        "simulated_per_wall_s_at_1x": played_at_1x,
        "frame_rate_hz_1x_by_layers": per_layers,
        "frame_rate_hz_1x_full_quality": full_rate,
        "playing_wall_s": play_wall_s,
        "ideal_30s_wall_ms": wall_ms,
        "real_time_factor": 30.0e3 / wall_ms,
        "kp_y_after_drag": kp,
        "compensation_before": before,
        "compensation_after": after,
        "screenshot": format!("{}x{}, {} leg pixels", w, h, pixels),
        "right_arm_side_px": {"extent": arm_extent_px, "thickness": arm_thickness_px},
    })
}

/// The arm check of the browser test, on the renderer's golden side frame (the same visual
/// geometry, drawn natively): it finds the right arm and reads a limb. This runs without a
/// browser, so a change of the analysis is checked on every test run.
#[test]
fn the_arm_check_finds_a_limb_in_the_golden_side_frame() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("golden/walk_12s_side.png");
    let png = std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let (extent, thickness) = right_arm_extent(&png, 1.0).expect("the right arm is found");
    eprintln!("right arm: {extent} px in extent, {thickness:.1} px thick");
    assert!(extent >= 30, "{extent} px");
    assert!(
        thickness > 2.0 && thickness < 0.3 * extent as f64,
        "{thickness} px thick, {extent} px in extent"
    );
}
