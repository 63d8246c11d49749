// Report stage: the page's own style sheet and script (uPlot itself comes from npm, inlined by
// cmake/report_assets.cmake). Plain ES2017, no modules, no network.
#include "html_model.hpp"

namespace kneeimu::detail {

std::string_view report_css() {
    return R"CSS(
:root { --fg:#1d232b; --muted:#5b6570; --line:#d9dee3; --accent:#1f77b4; --good:#2e7d32; --marginal:#b26a00; --poor:#c62828; }
* { box-sizing: border-box; }
body { font: 14px/1.45 -apple-system, "Segoe UI", Roboto, Helvetica, Arial, sans-serif; color: var(--fg);
       margin: 0 auto; padding: 16px 24px 40px; max-width: 1200px; }
h1 { font-size: 22px; margin: 4px 0 2px; }
h2 { font-size: 18px; margin: 0 0 8px; border-bottom: 2px solid var(--line); padding-bottom: 4px; }
h3 { font-size: 15px; margin: 16px 0 6px; }
section { margin: 22px 0 10px; }
p.meta, .note, figcaption { color: var(--muted); font-size: 12.5px; }
nav.toc a { margin-right: 12px; color: var(--accent); text-decoration: none; }
.controls { margin: 6px 0; display: flex; flex-wrap: wrap; gap: 6px; align-items: center; font-size: 12.5px; }
.controls button { font: inherit; padding: 2px 9px; border: 1px solid #aab4be; background: #f6f8fa; border-radius: 4px; cursor: pointer; }
.controls button:hover { background: #e9eef3; }
.chart { width: 100%; min-height: 200px; }
.pair { display: grid; grid-template-columns: repeat(auto-fit, minmax(420px, 1fr)); gap: 16px; }
table { border-collapse: collapse; margin: 6px 0 10px; font-size: 13px; }
th, td { border-bottom: 1px solid var(--line); padding: 3px 10px 3px 6px; text-align: left; vertical-align: top; }
th { background: #f3f5f7; font-weight: 600; }
td.num { text-align: right; font-variant-numeric: tabular-nums; white-space: nowrap; }
.verdict { display: inline-block; padding: 1px 10px; border-radius: 10px; color: #fff; font-weight: 600; }
.verdict.good { background: var(--good); } .verdict.marginal { background: var(--marginal); } .verdict.poor { background: var(--poor); }
.swatch { display: inline-block; width: 14px; height: 10px; margin: 0 4px 0 10px; vertical-align: baseline; }
details summary { cursor: pointer; color: var(--accent); margin: 4px 0; }
.u-legend { font-size: 12px; }
.u-legend .u-series > * { padding: 2px 4px; }
@media print {
  @page { size: A4; margin: 14mm 12mm; }
  body { max-width: none; padding: 0; font-size: 11pt; }
  .controls, nav.toc, .no-print, details > summary { display: none !important; }
  section { break-before: page; page-break-before: always; margin-top: 0; }
  section:first-of-type { break-before: auto; page-break-before: auto; }
  figure, table, .uplot, .chart { break-inside: avoid; page-break-inside: avoid; }
  .chart, .uplot, .uplot canvas { max-width: 100% !important; }
  .pair { grid-template-columns: 1fr 1fr; gap: 8px; }
  a { color: inherit; text-decoration: none; }
  h2, h3 { break-after: avoid; page-break-after: avoid; }
  .pair:has(> :only-child) { grid-template-columns: 1fr; }
  th { background: #eee !important; -webkit-print-color-adjust: exact; print-color-adjust: exact; }
  .verdict, .swatch { -webkit-print-color-adjust: exact; print-color-adjust: exact; }
}
)CSS";
}

std::string_view report_js() {
    return R"JS(
(function () {
  "use strict";
  var data = JSON.parse(document.getElementById("kneeimu-data").textContent);
  var charts = [];  // {plot, el, height}
  var NOPTS = { show: false };
  var COL = { fused: "#1f77b4", gyr: "#9467bd", acc: "#2ca02c", repaired: "rgba(244,162,89,0.40)",
              gyro: "rgba(158,202,225,0.45)", sts: "rgba(120,200,120,0.18)", norm: "rgba(150,150,150,0.28)",
              sd: "rgba(31,119,180,0.22)", stride: "rgba(31,119,180,0.16)" };

  function widthOf(el) { return Math.max(320, Math.floor(el.getBoundingClientRect().width || el.clientWidth || 800)); }
  function nullify(a) { return a ? a.map(function (v) { return v === null ? null : v; }) : null; }

  // Shaded x-intervals behind the series.
  function intervals(u, list, fill) {
    var ctx = u.ctx, top = u.bbox.top, h = u.bbox.height, left = u.bbox.left, right = left + u.bbox.width;
    var x0 = u.scales.x.min, x1 = u.scales.x.max, minW = Math.max(1, devicePixelRatio);
    ctx.save();
    ctx.fillStyle = fill;
    for (var i = 0; i < list.length; i++) {
      var a = list[i][0], b = list[i][1];
      if (b < x0 || a > x1) continue;
      var pa = Math.max(left, u.valToPos(a, "x", true)), pb = Math.min(right, u.valToPos(b, "x", true));
      ctx.fillRect(pa, top, Math.max(minW, pb - pa), h);
    }
    ctx.restore();
  }

  // Mouse wheel zooms x around the cursor; uPlot itself gives drag-to-zoom and double-click reset.
  function setX(u, full, lo, hi) {
    if (hi - lo >= full[1] - full[0]) { lo = full[0]; hi = full[1]; }
    if (lo < full[0]) { hi += full[0] - lo; lo = full[0]; }
    if (hi > full[1]) { lo -= hi - full[1]; hi = full[1]; }
    u.setScale("x", { min: lo, max: hi });
  }
  function wheelZoom(u, full) {
    u.over.addEventListener("wheel", function (e) {
      e.preventDefault();
      var xs = u.scales.x, r = xs.max - xs.min, f = e.deltaY < 0 ? 0.75 : 1 / 0.75;
      var at = u.posToVal(e.offsetX, "x"), lo = at - (at - xs.min) * f;
      setX(u, full, lo, lo + r * f);
    }, { passive: false });
  }
  function pan(u, full, frac) {
    var xs = u.scales.x, r = xs.max - xs.min;
    setX(u, full, xs.min + frac * r, xs.max + frac * r);
  }
  function zoom(u, full, f) {
    var xs = u.scales.x, c = 0.5 * (xs.min + xs.max), r = (xs.max - xs.min) * f;
    setX(u, full, c - r / 2, c + r / 2);
  }
  function controls(id, u, full) {
    var box = document.getElementById(id);
    if (!box) return;
    var acts = { "zoom-in": function () { zoom(u, full, 0.5); }, "zoom-out": function () { zoom(u, full, 2); },
                 "pan-left": function () { pan(u, full, -0.5); }, "pan-right": function () { pan(u, full, 0.5); },
                 "reset": function () { u.setScale("x", { min: full[0], max: full[1] }); } };
    box.querySelectorAll("button[data-act]").forEach(function (b) {
      b.addEventListener("click", function () { acts[b.getAttribute("data-act")](); });
    });
  }

  function angleChart() {
    var el = document.getElementById("chart-angle");
    if (!el || !data.angles) return;
    var A = data.angles, full = [A.t[0], A.t[A.t.length - 1]];
    var series = [{ label: "time [s]", value: function (u, v) { return v == null ? "-" : v.toFixed(2) + " s"; } },
                  { label: "fused", stroke: COL.fused, width: 1.5, value: function (u, v) { return v == null ? "-" : v.toFixed(1) + "\u00b0"; } }];
    var cols = [A.t, A.fused];
    if (A.gyr) { series.push({ label: "gyroscope only", stroke: COL.gyr, width: 1, dash: [4, 2], show: false,
                               value: function (u, v) { return v == null ? "-" : v.toFixed(1) + "\u00b0"; } }); cols.push(A.gyr); }
    if (A.acc) { series.push({ label: "accelerometer only", stroke: COL.acc, width: 1, show: false, spanGaps: false,
                               value: function (u, v) { return v == null ? "-" : v.toFixed(1) + "\u00b0"; } }); cols.push(nullify(A.acc)); }
    var opts = {
      width: widthOf(el), height: 340,
      cursor: { drag: { x: true, y: false, setScale: true } },
      scales: { x: { time: false } },
      axes: [{ label: "time [s]" }, { label: "knee flexion [deg]" }],
      series: series,
      hooks: { drawAxes: [function (u) {
        intervals(u, data.sts || [], COL.sts);
        intervals(u, data.flags.gyro_only, COL.gyro);
        intervals(u, data.flags.repaired, COL.repaired);
      }] }
    };
    var u = new uPlot(opts, cols, el);
    wheelZoom(u, full);
    controls("controls-angle", u, full);
    charts.push({ plot: u, el: el, height: 340 });
  }

  function cycleChart(side) {
    var el = document.getElementById("chart-cycle-" + (side.name || "knee"));
    if (!el) return;
    var pct = [], nlo = [], nhi = [], lo = [], hi = [];
    for (var i = 0; i <= 100; i++) {
      pct.push(i);
      nlo.push(data.normative.mean[i] - data.normative.sd[i]);
      nhi.push(data.normative.mean[i] + data.normative.sd[i]);
      var m = side.mean.length ? side.mean[i] : null, s = side.sd.length ? side.sd[i] : null;
      lo.push(m == null || s == null ? null : m - s);
      hi.push(m == null || s == null ? null : m + s);
    }
    var deg = function (u, v) { return v == null ? "-" : v.toFixed(1) + "\u00b0"; };
    var showStrides = true;
    var opts = {
      width: widthOf(el), height: 340,
      cursor: { drag: { x: true, y: false, setScale: true } },
      scales: { x: { time: false, range: [0, 100] } },
      axes: [{ label: "gait cycle [%]" }, { label: "knee flexion [deg]" }],
      series: [
        { label: "cycle", value: function (u, v) { return v == null ? "-" : v + " %"; } },
        { label: "healthy \u22121 SD", stroke: "rgba(120,120,120,0.5)", width: 0.5, value: deg, points: NOPTS },
        { label: "healthy +1 SD", stroke: "rgba(120,120,120,0.5)", width: 0.5, value: deg, points: NOPTS },
        { label: "healthy mean", stroke: "#888", width: 1, dash: [5, 3], value: deg, points: NOPTS },
        { label: "\u22121 SD", stroke: "rgba(31,119,180,0.4)", width: 0.5, value: deg, points: NOPTS },
        { label: "+1 SD", stroke: "rgba(31,119,180,0.4)", width: 0.5, value: deg, points: NOPTS },
        { label: "mean", stroke: COL.fused, width: 2.2, value: deg, points: NOPTS }
      ],
      bands: [{ series: [2, 1], fill: COL.norm }, { series: [5, 4], fill: COL.sd }],
      hooks: { drawAxes: [function (u) {
        if (!showStrides) return;
        var ctx = u.ctx;
        ctx.save();
        ctx.beginPath();
        ctx.rect(u.bbox.left, u.bbox.top, u.bbox.width, u.bbox.height);
        ctx.clip();
        ctx.strokeStyle = COL.stride;
        ctx.lineWidth = Math.max(1, devicePixelRatio);
        side.strides.forEach(function (c) {
          ctx.beginPath();
          for (var k = 0; k < c.length; k++) {
            var x = u.valToPos(k, "x", true), y = u.valToPos(c[k], "y", true);
            if (k) ctx.lineTo(x, y); else ctx.moveTo(x, y);
          }
          ctx.stroke();
        });
        ctx.restore();
      }] }
    };
    var u = new uPlot(opts, [pct, nlo, nhi, data.normative.mean, lo, hi, side.mean.length ? side.mean : pct.map(function () { return null; })], el);
    var box = document.getElementById("strides-toggle-" + (side.name || "knee"));
    if (box) box.addEventListener("change", function () { showStrides = box.checked; u.redraw(false, false); });
    charts.push({ plot: u, el: el, height: 340 });
  }

  function atLeast5(u, a, b) {
    if (a == null || b == null) return [0, 10];
    var c = 0.5 * (a + b), h = Math.max(0.6 * (b - a), 5);
    return [Math.floor(c - h), Math.ceil(c + h)];
  }
  function walkChart() {
    var el = document.getElementById("chart-walk");
    if (!el || !data.walk || data.walk.t.length < 2) return;
    var u = new uPlot({
      width: widthOf(el), height: 260,
      // At least +-5 around the middle, so that small changes do not look large.
      scales: { x: { time: false }, cad: { range: atLeast5 }, deg: { range: atLeast5 } },
      axes: [{ label: "window start [min]" }, { scale: "cad", label: "cadence [steps/min]", size: 64 },
             { scale: "deg", label: "peak swing flexion [deg]", side: 1, size: 64, grid: { show: false } }],
      series: [{ label: "window start" },
               { label: "cadence", scale: "cad", stroke: "#d62728", width: 2, points: { show: true, size: 6 } },
               { label: "mean peak swing flexion", scale: "deg", stroke: COL.fused, width: 2, points: { show: true, size: 6 } }]
    }, [data.walk.t, data.walk.cadence, data.walk.peak], el);
    charts.push({ plot: u, el: el, height: 260 });
  }

  function resizeAll() {
    charts.forEach(function (c) { c.plot.setSize({ width: widthOf(c.el), height: c.height }); });
  }

  angleChart();
  (data.sides || []).forEach(cycleChart);
  walkChart();

  var t = null;
  window.addEventListener("resize", function () { clearTimeout(t); t = setTimeout(resizeAll, 100); });
  // Print: open the collapsed tables and fit the charts to the page width.
  var opened = [];
  window.addEventListener("beforeprint", function () {
    document.querySelectorAll("details:not([open]):not(.no-print)").forEach(function (d) { d.open = true; opened.push(d); });
    charts.forEach(function (c) {
      var pair = c.el.closest(".pair"), half = pair && pair.children.length > 1 ? 0.5 : 1;
      c.plot.setSize({ width: Math.floor(680 * half), height: Math.floor(c.height * (half < 1 ? 0.8 : 0.75)) });
    });
  });
  window.addEventListener("afterprint", function () {
    opened.forEach(function (d) { d.open = false; });
    opened = [];
    resizeAll();
  });
  var pb = document.getElementById("print-button");
  if (pb) pb.addEventListener("click", function () { window.print(); });
  document.documentElement.setAttribute("data-charts-ready", String(charts.length));
})();
)JS";
}

}  // namespace kneeimu::detail
