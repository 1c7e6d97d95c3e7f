// mislab report viewer: flip between the reference, every estimator's
// mean, its relMSE map and its first run; two panes (A, B) with one
// shared zoom and pan; an exposure slider; the pixel values under the
// cursor. Reads the JSON of <script id="viewer-data"> (see
// src/plot/viewer.rs): half floats, little endian, base64. No network.
(function () {
  "use strict";
  var el = document.getElementById("viewer-data");
  if (!el) return;
  var D = JSON.parse(el.textContent);
  var W = D.width, H = D.height;

  // Half float (IEEE binary16) to number.
  function halfToFloat(h) {
    var s = (h & 0x8000) ? -1 : 1, e = (h >> 10) & 0x1f, f = h & 0x3ff;
    if (e === 0) return s * f * Math.pow(2, -24);
    if (e === 31) return f ? NaN : s * Infinity;
    return s * (1 + f / 1024) * Math.pow(2, e - 15);
  }
  function decode(b64) {
    var bin = atob(b64), n = bin.length >> 1, out = new Float32Array(n);
    for (var i = 0; i < n; i++) {
      out[i] = halfToFloat(bin.charCodeAt(2 * i) | (bin.charCodeAt(2 * i + 1) << 8));
    }
    return out;
  }
  var images = D.images.map(function (im) {
    return { id: im.id, label: im.label, channels: im.channels,
             logRange: im.log_range, values: decode(im.data) };
  });
  function byId(id) {
    for (var i = 0; i < images.length; i++) if (images[i].id === id) return i;
    return -1;
  }

  // Colour maps: sRGB transfer; viridis LUT from the page (VIRIDIS).
  function srgb(v) {
    v = v <= 0 ? 0 : v >= 1 ? 1 : v;
    return v <= 0.0031308 ? 12.92 * v : 1.055 * Math.pow(v, 1 / 2.4) - 0.055;
  }
  var VIR = D.viridis || [[68, 1, 84], [253, 231, 37]];
  function viridis(t) {
    var x = Math.max(0, Math.min(1, t)) * (VIR.length - 1);
    var k = Math.min(VIR.length - 2, Math.floor(x)), f = x - k;
    return [0, 1, 2].map(function (c) { return Math.round(VIR[k][c] * (1 - f) + VIR[k + 1][c] * f); });
  }

  // Exposure on the slider's 0.1 grid.
  var ev0 = Math.round(D.stops * 10) / 10;
  var state = { a: 1 < images.length ? 1 : 0, b: byId("reference"), ev: ev0,
                zoom: 1, x: 0, y: 0 };
  if (state.b < 0) state.b = 0;
  var panes = [document.getElementById("pane-a"), document.getElementById("pane-b")];
  var bufs = panes.map(function () { var c = document.createElement("canvas"); c.width = W; c.height = H; return c; });
  var slider = document.getElementById("exposure");
  var evText = document.getElementById("exposure-value");
  var readout = document.getElementById("readout");
  var labels = [document.getElementById("label-a"), document.getElementById("label-b")];
  var selB = document.getElementById("select-b");

  function paintBuffer(k) {
    var im = images[k === 0 ? state.a : state.b], ctx = bufs[k].getContext("2d");
    var out = ctx.createImageData(W, H), d = out.data, v = im.values;
    var scale = Math.pow(2, state.ev);
    for (var p = 0; p < W * H; p++) {
      var r, g, b;
      if (im.channels === 3) {
        var R = v[3 * p], G = v[3 * p + 1], B = v[3 * p + 2];
        if (!isFinite(R) || !isFinite(G) || !isFinite(B)) { r = 255; g = 0; b = 255; }
        else { r = srgb(R * scale) * 255 + 0.5 | 0; g = srgb(G * scale) * 255 + 0.5 | 0; b = srgb(B * scale) * 255 + 0.5 | 0; }
      } else {
        var x = v[p], lr = im.logRange || [1e-3, 1];
        if (!(x > 0) || !isFinite(x)) { r = g = b = 150; }
        else {
          var t = (Math.log10(x) - Math.log10(lr[0])) / (Math.log10(lr[1]) - Math.log10(lr[0]));
          var c = t > 1 ? [215, 25, 28] : viridis(t); r = c[0]; g = c[1]; b = c[2];
        }
      }
      d[4 * p] = r; d[4 * p + 1] = g; d[4 * p + 2] = b; d[4 * p + 3] = 255;
    }
    ctx.putImageData(out, 0, 0);
  }
  function draw() {
    panes.forEach(function (c, k) {
      var ctx = c.getContext("2d");
      ctx.setTransform(1, 0, 0, 1, 0, 0);
      ctx.fillStyle = "#444"; ctx.fillRect(0, 0, c.width, c.height);
      ctx.imageSmoothingEnabled = false;
      ctx.setTransform(state.zoom, 0, 0, state.zoom, state.x, state.y);
      ctx.drawImage(bufs[k], 0, 0);
    });
    labels[0].textContent = "A: " + images[state.a].label;
    labels[1].textContent = "B: " + images[state.b].label;
    document.querySelectorAll("#viewer-buttons button").forEach(function (b) {
      b.classList.toggle("active", b.dataset.id === images[state.a].id);
    });
    selB.value = images[state.b].id;
    slider.value = state.ev;
    evText.textContent = (state.ev >= 0 ? "+" : "") + state.ev.toFixed(1) + " EV";
  }
  function refresh() { paintBuffer(0); paintBuffer(1); draw(); }
  function fit() {
    var c = panes[0];
    state.zoom = Math.min(c.width / W, c.height / H);
    state.x = (c.width - W * state.zoom) / 2; state.y = (c.height - H * state.zoom) / 2;
    draw();
  }
  function selectA(k) { if (k >= 0 && k < images.length) { state.a = k; refresh(); } }
  function selectB(k) { if (k >= 0 && k < images.length) { state.b = k; refresh(); } }
  function setExposure(ev) { state.ev = Math.round(ev * 10) / 10; refresh(); }

  // Buttons and the B selector.
  var box = document.getElementById("viewer-buttons");
  images.forEach(function (im, k) {
    var b = document.createElement("button");
    b.textContent = (k < 9 ? (k + 1) + " " : "") + im.label;
    b.dataset.id = im.id; b.type = "button";
    b.addEventListener("click", function () { selectA(k); });
    box.appendChild(b);
    var o = document.createElement("option"); o.value = im.id; o.textContent = im.label;
    selB.appendChild(o);
  });
  selB.addEventListener("change", function () { selectB(byId(selB.value)); });
  slider.min = Math.floor(D.stops) - 10; slider.max = Math.ceil(D.stops) + 10; slider.step = 0.1;
  slider.addEventListener("input", function () { setExposure(parseFloat(slider.value)); });

  // Pixel readout under the cursor, for both panes.
  function fmt(v) { return isFinite(v) ? v.toPrecision(5) : String(v); }
  function values(k, px, py) {
    var im = images[k], p = py * W + px, n = im.channels;
    return Array.prototype.slice.call(im.values.subarray(n * p, n * p + n));
  }
  function showPixel(px, py) {
    if (px < 0 || py < 0 || px >= W || py >= H) { readout.textContent = "outside the image"; return; }
    var a = values(state.a, px, py), b = values(state.b, px, py);
    readout.dataset.x = px; readout.dataset.y = py;
    readout.dataset.a = JSON.stringify(a);
    readout.textContent = "(" + px + ", " + py + ")  A: " + a.map(fmt).join(" ") +
      "  B: " + b.map(fmt).join(" ");
  }
  var drag = null;
  panes.forEach(function (c) {
    c.addEventListener("mousemove", function (e) {
      var r = c.getBoundingClientRect();
      var sx = (e.clientX - r.left) * c.width / r.width, sy = (e.clientY - r.top) * c.height / r.height;
      if (drag) { state.x += sx - drag[0]; state.y += sy - drag[1]; drag = [sx, sy]; draw(); }
      showPixel(Math.floor((sx - state.x) / state.zoom), Math.floor((sy - state.y) / state.zoom));
    });
    c.addEventListener("mousedown", function (e) {
      var r = c.getBoundingClientRect();
      drag = [(e.clientX - r.left) * c.width / r.width, (e.clientY - r.top) * c.height / r.height];
    });
    c.addEventListener("wheel", function (e) {
      e.preventDefault();
      var r = c.getBoundingClientRect();
      var sx = (e.clientX - r.left) * c.width / r.width, sy = (e.clientY - r.top) * c.height / r.height;
      var f = e.deltaY < 0 ? 1.25 : 0.8;
      state.x = sx - (sx - state.x) * f; state.y = sy - (sy - state.y) * f; state.zoom *= f;
      draw();
    }, { passive: false });
  });
  window.addEventListener("mouseup", function () { drag = null; });

  // Keys: 1–9 select A, ←/→ cycle A, space swaps A and B, r: A = reference,
  // +/− exposure, 0 resets the exposure, f fits the view.
  document.addEventListener("keydown", function (e) {
    if (e.target && (e.target.tagName === "SELECT" || e.target.tagName === "INPUT")) return;
    var k = e.key;
    if (k >= "1" && k <= "9") selectA(parseInt(k, 10) - 1);
    else if (k === "ArrowRight") selectA((state.a + 1) % images.length);
    else if (k === "ArrowLeft") selectA((state.a + images.length - 1) % images.length);
    else if (k === " ") { var t = state.a; state.a = state.b; state.b = t; refresh(); e.preventDefault(); }
    else if (k === "r") selectA(byId("reference"));
    else if (k === "+" || k === "=") setExposure(state.ev + 0.5);
    else if (k === "-") setExposure(state.ev - 0.5);
    else if (k === "0") setExposure(ev0);
    else if (k === "f") fit();
    else return;
  });

  // For scripts and the browser test (tests/browser.rs).
  window.mislabViewer = {
    state: state, images: images.map(function (i) { return i.id; }),
    select: function (id) { selectA(byId(id)); }, setExposure: setExposure,
    fit: fit, values: function (id, x, y) { return values(byId(id), x, y); }
  };
  refresh(); fit();
  document.getElementById("viewer").dataset.ready = "1";
})();
