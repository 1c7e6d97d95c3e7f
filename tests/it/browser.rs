//! The report's image viewer in a real browser: a tiny experiment is run
//! and plotted, `report.html` is loaded from disk in headless Chromium
//! driven through chromedriver (plain W3C WebDriver over HTTP), and the
//! test clicks an estimator's button, flips to the reference with a key,
//! changes the exposure with the slider, moves the pointer over the image
//! and checks the pixel readout against the EXR of the store (half-float
//! precision), and that the exposure brightened the drawn pixel.
//!
//! Needs `chromium` and `chromedriver` (Debian `chromium`,
//! `chromium-driver`); without them the test says so and passes, unless
//! `MISLAB_BROWSER_REQUIRED=1` (set by tests/browser/run.sh, which
//! installs them). Run: `tests/browser/run.sh`.

use std::io::{Read, Write};
use std::net::{TcpListener, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use mislab::experiment::{run, RunOptions, Spec};
use mislab::image::read_exr;
use serde_json::{json, Value};

/// The W3C name of an element reference in WebDriver JSON.
const ELEMENT: &str = "element-6066-11e4-a52e-4f735466cecf";

fn which(names: &[&str]) -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    for dir in std::env::split_paths(&path) {
        for n in names {
            let p = dir.join(n);
            if p.is_file() {
                return Some(p);
            }
        }
    }
    None
}

/// One HTTP/1.1 request to chromedriver; returns the JSON body.
fn http(port: u16, method: &str, path: &str, body: Option<&Value>) -> Value {
    if std::env::var_os("MISLAB_BROWSER_TRACE").is_some() {
        eprintln!("webdriver: {method} {path}");
    }
    let mut s = TcpStream::connect(("127.0.0.1", port)).expect("connect to chromedriver");
    s.set_read_timeout(Some(Duration::from_secs(90))).unwrap();
    let body = body.map(|b| b.to_string()).unwrap_or_default();
    let req = format!(
        "{method} {path} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nContent-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{body}",
        body.len()
    );
    s.write_all(req.as_bytes()).unwrap();
    // Read the head, then exactly Content-Length bytes (chromedriver may
    // keep the connection open) or the chunks of a chunked body.
    let mut raw = Vec::new();
    let mut buf = [0u8; 65536];
    let head_end = loop {
        let n = s.read(&mut buf).expect("read from chromedriver");
        assert!(n > 0, "{method} {path}: connection closed before the head");
        raw.extend_from_slice(&buf[..n]);
        if let Some(k) = raw.windows(4).position(|w| w == b"\r\n\r\n") {
            break k + 4;
        }
    };
    let head = String::from_utf8_lossy(&raw[..head_end]).to_ascii_lowercase();
    let length = head
        .lines()
        .find_map(|l| l.strip_prefix("content-length:"))
        .map(|v| v.trim().parse::<usize>().unwrap());
    let chunked = head.contains("transfer-encoding: chunked");
    let complete = |raw: &[u8]| match length {
        Some(n) => raw.len() >= head_end + n,
        None if chunked => raw.ends_with(b"0\r\n\r\n"),
        None => false,
    };
    while !complete(&raw) {
        let n = s.read(&mut buf).expect("read from chromedriver");
        if n == 0 {
            break;
        }
        raw.extend_from_slice(&buf[..n]);
    }
    let body = String::from_utf8_lossy(&raw[head_end..]).into_owned();
    let decoded;
    let mut rest = body.as_str();
    if chunked {
        let mut out = String::new();
        let mut r = rest;
        while let Some((len, tail)) = r.split_once("\r\n") {
            let n = usize::from_str_radix(len.trim(), 16).unwrap_or(0);
            if n == 0 {
                break;
            }
            out.push_str(&tail[..n]);
            r = &tail[n + 2..];
        }
        decoded = out;
        rest = &decoded;
    }
    let v: Value = serde_json::from_str(rest)
        .unwrap_or_else(|e| panic!("{method} {path}: not JSON ({e}): {rest}"));
    if v["value"].get("error").is_some() {
        panic!("{method} {path}: {}", v["value"]);
    }
    v["value"].clone()
}

struct Driver {
    child: Child,
    port: u16,
    session: String,
}

impl Drop for Driver {
    fn drop(&mut self) {
        // Close the browser (chromedriver answers before it is gone), then
        // stop chromedriver.
        let _ = TcpStream::connect(("127.0.0.1", self.port)).map(|mut s| {
            let _ = s.set_read_timeout(Some(Duration::from_secs(10)));
            let req = format!(
                "DELETE /session/{} HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Length: 0\r\nConnection: close\r\n\r\n",
                self.session
            );
            let _ = s.write_all(req.as_bytes());
            let _ = s.read(&mut [0u8; 4096]);
        });
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Driver {
    fn start(chromedriver: &Path, chromium: &Path, profile: &Path) -> Driver {
        let port = TcpListener::bind("127.0.0.1:0")
            .unwrap()
            .local_addr()
            .unwrap()
            .port();
        let child = Command::new(chromedriver)
            .arg(format!("--port={port}"))
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("start chromedriver");
        let t0 = Instant::now();
        while TcpStream::connect(("127.0.0.1", port)).is_err() {
            assert!(
                t0.elapsed() < Duration::from_secs(30),
                "chromedriver did not start"
            );
            std::thread::sleep(Duration::from_millis(100));
        }
        let mut d = Driver {
            child,
            port,
            session: String::new(),
        };
        let args = [
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--disable-dev-shm-usage",
            "--window-size=1400,1100",
        ]
        .iter()
        .map(|s| s.to_string())
        .chain([format!("--user-data-dir={}", profile.display())])
        .collect::<Vec<_>>();
        let caps = json!({"capabilities": {"alwaysMatch": {"goog:chromeOptions": {
            "binary": chromium.display().to_string(), "args": args }}}});
        let v = http(port, "POST", "/session", Some(&caps));
        d.session = v["sessionId"].as_str().expect("a session id").to_string();
        d
    }
    fn cmd(&self, method: &str, what: &str, body: Option<Value>) -> Value {
        http(
            self.port,
            method,
            &format!("/session/{}{what}", self.session),
            body.as_ref(),
        )
    }
    fn script(&self, js: &str) -> Value {
        self.cmd(
            "POST",
            "/execute/sync",
            Some(json!({"script": js, "args": []})),
        )
    }
    fn element(&self, css: &str) -> String {
        let v = self.cmd(
            "POST",
            "/element",
            Some(json!({"using": "css selector", "value": css})),
        );
        match v[ELEMENT].as_str() {
            Some(e) => e.to_string(),
            None => panic!("no element {css}: {v}"),
        }
    }
    fn text(&self, css: &str) -> String {
        let e = self.element(css);
        self.cmd("GET", &format!("/element/{e}/text"), None)
            .as_str()
            .unwrap_or_default()
            .to_string()
    }
    /// Presses `keys` on the focused element (the page's body).
    fn press(&self, keys: &str) {
        let mut acts = Vec::new();
        for k in keys.chars() {
            acts.push(json!({"type": "keyDown", "value": k.to_string()}));
            acts.push(json!({"type": "keyUp", "value": k.to_string()}));
        }
        self.cmd(
            "POST",
            "/actions",
            Some(json!({"actions": [{"type": "key", "id": "keyboard", "actions": acts}]})),
        );
    }
    fn keys(&self, css: &str, keys: &str) {
        let e = self.element(css);
        self.cmd(
            "POST",
            &format!("/element/{e}/value"),
            Some(json!({"text": keys})),
        );
    }
    /// Moves the mouse to `(dx, dy)` CSS pixels from the element's centre.
    fn hover(&self, css: &str, dx: i64, dy: i64) {
        self.script(&format!(
            "document.querySelector(\"{css}\").scrollIntoView({{block: 'center'}});"
        ));
        let e = self.element(css);
        self.cmd(
            "POST",
            "/actions",
            Some(json!({"actions": [{"type": "pointer", "id": "mouse",
                "parameters": {"pointerType": "mouse"},
                "actions": [{"type": "pointerMove", "duration": 0,
                             "origin": {ELEMENT: e}, "x": dx, "y": dy}]}]})),
        );
    }
}

/// The readout: (pixel x, pixel y, values of pane A) from its data
/// attributes, and the numbers printed after "A:" in its text.
fn readout(d: &Driver) -> ((u32, u32, Vec<f64>), Vec<f64>) {
    let v = d.script(
        "var r = document.getElementById('readout'); return [r.dataset.x, r.dataset.y, r.dataset.a, r.textContent];",
    );
    let x: u32 = v[0].as_str().expect("readout x").parse().unwrap();
    let y: u32 = v[1].as_str().expect("readout y").parse().unwrap();
    let a: Vec<f64> = serde_json::from_str(v[2].as_str().unwrap()).unwrap();
    let text = v[3].as_str().unwrap();
    let after_a = text.split("A:").nth(1).unwrap().split("B:").next().unwrap();
    let shown: Vec<f64> = after_a
        .split_whitespace()
        .map(|t| t.parse().unwrap())
        .collect();
    ((x, y, a), shown)
}

/// Checks pane A's readout at the image centre against `exr`.
fn check_readout(d: &Driver, exr: &Path, what: &str) {
    d.hover("#pane-a", 0, 0);
    let ((x, y, a), shown) = readout(d);
    let img = read_exr(exr).unwrap();
    assert!(
        x.abs_diff(img.width / 2) <= 1 && y.abs_diff(img.height / 2) <= 1,
        "{what}: the pointer at the canvas centre reads pixel ({x}, {y}) of {}×{}",
        img.width,
        img.height
    );
    let want = img.get(x, y);
    assert_eq!(a.len(), 3, "{what}: {a:?}");
    for c in 0..3 {
        let w = want[c] as f64;
        // Half floats: 11 significant bits; the text: 5 significant digits.
        let tol = 1e-3 * w.abs() + 1e-7;
        assert!(
            (a[c] - w).abs() <= tol,
            "{what} channel {c}: viewer {} vs EXR {w}",
            a[c]
        );
        assert!(
            (shown[c] - w).abs() <= tol,
            "{what} channel {c}: readout text {} vs EXR {w}",
            shown[c]
        );
    }
}

/// The drawn colour of pane A's centre pixel.
fn centre_colour(d: &Driver) -> Vec<u64> {
    let v = d.script(
        "var c = document.getElementById('pane-a'); var p = c.getContext('2d').getImageData(c.width / 2, c.height / 2, 1, 1).data; return [p[0], p[1], p[2]];",
    );
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_u64().unwrap())
        .collect()
}

#[test]
fn viewer_flips_exposes_and_reads_pixels_in_chromium() {
    let required = std::env::var("MISLAB_BROWSER_REQUIRED").is_ok_and(|v| v == "1");
    let (Some(chromium), Some(chromedriver)) = (
        which(&["chromium", "chromium-browser", "google-chrome"]),
        which(&["chromedriver"]),
    ) else {
        assert!(!required, "chromium or chromedriver not found on PATH");
        eprintln!(
            "skipped: chromium and chromedriver not found (tests/browser/run.sh installs them)"
        );
        return;
    };
    let dir = std::env::temp_dir().join(format!("mislab-browser-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let spec = Spec::parse(
        r#"{"name":"browser","scene":"cornell","resolution":[32,24],"max_vertices":4,
            "estimators":["nee","balance"],"pyramid":true,"spp":2,"runs":3,
            "reference":{"estimator":"balance","spp":16,"batches":2},"seed":3}"#,
        "browser.json",
    )
    .unwrap();
    let opts = RunOptions {
        out: Some(dir.join("results/browser")),
        references: Some(dir.join("refs")),
        quiet: true,
        ..Default::default()
    };
    let out = run(&spec, None, &opts).unwrap();
    mislab::plot::plot_all(&out).unwrap();
    let page = out.join("report.html");
    assert!(out.join("estimators/balance/run0.exr").is_file());

    let d = Driver::start(&chromedriver, &chromium, &dir.join("profile"));
    d.cmd(
        "POST",
        "/url",
        Some(json!({"url": format!("file://{}", page.display())})),
    );
    let t0 = Instant::now();
    while d.script("return document.getElementById('viewer').dataset.ready || ''") != json!("1") {
        assert!(
            t0.elapsed() < Duration::from_secs(30),
            "viewer never became ready"
        );
        std::thread::sleep(Duration::from_millis(100));
    }
    let ids = d.script("return window.mislabViewer.images");
    for id in [
        "reference",
        "mean:balance",
        "relmse:balance",
        "run0:balance",
        "mean:nee",
    ] {
        assert!(
            ids.as_array().unwrap().contains(&json!(id)),
            "{id} missing from {ids}"
        );
    }

    // Click balance's mean; the readout is its EXR.
    let b = d.element("#viewer-buttons button[data-id='mean:balance']");
    d.cmd("POST", &format!("/element/{b}/click"), Some(json!({})));
    assert!(
        d.text("#label-a").contains("balance: mean"),
        "{}",
        d.text("#label-a")
    );
    check_readout(&d, &out.join("estimators/balance/mean.exr"), "balance mean");

    // Flip to the first single run and to the reference with keys.
    let run0 = d.element("#viewer-buttons button[data-id='run0:balance']");
    d.cmd("POST", &format!("/element/{run0}/click"), Some(json!({})));
    check_readout(
        &d,
        &out.join("estimators/balance/run0.exr"),
        "balance run 1",
    );
    d.script("document.activeElement && document.activeElement.blur();");
    d.press("r");
    assert!(
        d.text("#label-a").contains("reference"),
        "{}",
        d.text("#label-a")
    );
    check_readout(&d, &out.join("reference/mean.exr"), "reference");

    // Exposure: +1 EV with the slider's arrow key (step 0.1) brightens
    // the drawn pixel and leaves the readout (radiance) unchanged.
    let before_ev: f64 = d
        .script("return window.mislabViewer.state.ev")
        .as_f64()
        .unwrap();
    let before = centre_colour(&d);
    d.keys("#exposure", &"\u{E014}".repeat(10));
    let after_ev: f64 = d
        .script("return window.mislabViewer.state.ev")
        .as_f64()
        .unwrap();
    assert!(
        (after_ev - before_ev - 1.0).abs() < 1e-6,
        "{before_ev} → {after_ev}"
    );
    let text = d.text("#exposure-value");
    assert!(text.contains("EV"), "{text}");
    let after = centre_colour(&d);
    assert!(
        after.iter().sum::<u64>() > before.iter().sum::<u64>(),
        "+1 EV did not brighten the pixel: {before:?} → {after:?}"
    );
    check_readout(&d, &out.join("reference/mean.exr"), "reference after +1 EV");
    drop(d);
    let _ = std::fs::remove_dir_all(&dir);
}
