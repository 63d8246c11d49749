// The HTML report in a real browser: headless Chromium (Debian's /usr/bin/chromium) driven by
// playwright-core. Generates a simulated trial with the kneeimu command line, opens its report
// from file://, and checks: no console errors, no network requests, every chart drawn (non-blank
// canvas pixels), the numbers shown equal those in gait.json, and the print layout hides the
// controls. Writes a screenshot and a PDF into the artefact folder. Then runs hostile.test.mjs (the
// report from inputs full of markup: nothing injected runs or exists).
//
//   node tests/browser/report.test.mjs KNEEIMU_CLI ARTIFACT_DIR
//   KNEEIMU_UPDATE_SCREENSHOT=1 ... also copies the screenshot to docs/report.png (for the README)
//   and the real trial's (../shared/data/neura-walk-left, skipped where absent) to docs/report-screenshots/.
//   KNEEIMU_SHARED_WALK=DIR overrides where the real trial is.
//   KNEEIMU_CHROMIUM=/path/to/chromium overrides the browser.
import { execFileSync, spawnSync } from "node:child_process";
import fs from "node:fs";
import os from "node:os";
import path from "node:path";
import { fileURLToPath, pathToFileURL } from "node:url";

const here = path.dirname(fileURLToPath(import.meta.url));
const repo = path.resolve(here, "..", "..");
const [cli, artifacts = path.join(repo, "build", "report-artifacts")] = process.argv.slice(2);
const chromiumPath = process.env.KNEEIMU_CHROMIUM || "/usr/bin/chromium";

let failures = 0;
function check(ok, what) {
  if (ok) console.log(`ok    ${what}`);
  else { failures++; console.log(`FAIL  ${what}`); }
}
function fatal(msg) {
  console.error(`report.test: ${msg}`);
  process.exit(1);
}

if (Number(process.versions.node.split(".")[0]) < 20)
  fatal(`Node.js ${process.versions.node} is too old for playwright-core (20 or later needed)`);
if (!cli || !fs.existsSync(cli)) fatal(`usage: report.test.mjs KNEEIMU_CLI ARTIFACT_DIR (kneeimu binary '${cli}' not found)`);
if (!fs.existsSync(chromiumPath))
  fatal(`${chromiumPath} not found: this test needs Debian's chromium (scripts/setup.sh installs it: apt-get install chromium)`);
let chromium;
try {
  ({ chromium } = await import("playwright-core"));
} catch (e) {
  fatal(`playwright-core not installed (run scripts/setup.sh or 'npm ci' in ${repo}): ${e.message}`);
}

// A simulated trial through the command line: demo = simulate, calibrate, angle, gait, report;
// then both knees (the same leg twice) through gait --angles-right --report.
fs.rmSync(artifacts, { recursive: true, force: true });
const demo = path.join(artifacts, "demo");
fs.mkdirSync(demo, { recursive: true });
execFileSync(cli, ["demo", "-o", demo], { stdio: ["ignore", "ignore", "inherit"] });
execFileSync(cli, ["gait", "--angles", path.join(demo, "angles.csv"), "--angles-right", path.join(demo, "angles.csv"),
                   "-o", path.join(demo, "gait_both.json"), "--report", path.join(demo, "both.html")],
             { stdio: ["ignore", "ignore", "inherit"] });

const userDataDir = fs.mkdtempSync(path.join(os.tmpdir(), "kneeimu-chromium-"));
const context = await chromium.launchPersistentContext(userDataDir, {
  executablePath: chromiumPath,
  headless: true,
  chromiumSandbox: false,
  args: ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run", "--disable-background-networking",
         "--disable-component-update", "--disable-sync"],
  viewport: { width: 1280, height: 900 },
  deviceScaleFactor: 1,
});

function lookup(obj, key) {
  let v = obj;
  for (const k of key.split(".")) {
    if (v === null || v === undefined) return undefined;
    v = Array.isArray(v) ? v[Number(k)] : v[k];
  }
  return v;
}

async function openReport(html, gaitJson, label, shots = null) {
  const page = await context.newPage();
  const errors = [], requests = [];
  page.on("console", (m) => { if (m.type() === "error") errors.push(m.text()); });
  page.on("pageerror", (e) => errors.push(String(e)));
  const url = pathToFileURL(html).href;
  page.on("request", (r) => { if (r.url() !== url && !r.url().startsWith("data:")) requests.push(r.url()); });
  await page.goto(url, { waitUntil: "load" });
  await page.waitForSelector("html[data-charts-ready]", { timeout: 15000 });

  // Every chart drawn: a canvas of non-zero size with non-blank pixels.
  const charts = await page.$$eval("[data-chart]", (els) => els.map((el) => {
    const c = el.querySelector("canvas");
    if (!c) return { id: el.id, w: 0, h: 0, inked: 0 };
    const d = c.getContext("2d").getImageData(0, 0, c.width, c.height).data;
    let inked = 0;
    for (let i = 0; i < d.length; i += 4)
      if (d[i + 3] > 0 && !(d[i] > 245 && d[i + 1] > 245 && d[i + 2] > 245)) inked++;
    return { id: el.id, w: c.width, h: c.height, inked };
  }));
  check(charts.length >= (label === "both" ? 3 : 2), `${label}: ${charts.length} charts (${charts.map((c) => c.id).join(", ")})`);
  for (const c of charts) check(c.w > 100 && c.h > 100 && c.inked > 2000, `${label}: ${c.id} drawn (${c.w}x${c.h}, ${c.inked} inked px)`);

  // Numbers equal those in gait.json: the machine-readable value exactly, the text as formatted.
  const gait = JSON.parse(fs.readFileSync(gaitJson, "utf8"));
  const cells = await page.$$eval("[data-key][data-decimals]", (els) => els.map((e) => ({
    key: e.dataset.key, value: e.dataset.value, decimals: Number(e.dataset.decimals), text: e.textContent.trim() })));
  let bad = 0;
  for (const c of cells) {
    const want = lookup(gait, c.key);
    const got = JSON.parse(c.value);
    const same = JSON.stringify(got) === JSON.stringify(want === undefined ? null : want);
    let text = true;
    if (typeof want === "number") {
      const shown = Number(c.text);
      text = Number.isFinite(shown) && Math.abs(shown - want) <= 0.5 * 10 ** -c.decimals * (1 + 1e-9) &&
             c.text === shown.toFixed(c.decimals);
    }
    if (!same || !text) { bad++; if (bad < 10) console.log(`      ${c.key}: shown '${c.text}' / '${c.value}', gait.json ${want}`); }
  }
  check(cells.length > 40 && bad === 0, `${label}: ${cells.length} numbers shown equal gait.json (${bad} differ)`);
  for (const k of ["stride_count", "cadence_steps_per_min", "stride_time_s.mean", "peak_swing_flexion_deg.mean"])
    check(cells.some((c) => c.key === k), `${label}: ${k} shown`);

  if (shots) {
    await page.screenshot({ path: path.join(artifacts, `${shots}.png`) });
    await page.screenshot({ path: path.join(artifacts, `${shots}-full.png`), fullPage: true });
    await page.locator("#gait").screenshot({ path: path.join(artifacts, `${shots}-gait.png`) });
  }

  // Interaction: legend toggles and zoom work without errors.
  await page.click("#chart-angle .u-legend .u-series:nth-child(3)");
  const box = await page.$eval("#chart-angle .u-over", (e) => { const r = e.getBoundingClientRect(); return [r.x, r.y, r.width, r.height]; });
  await page.mouse.move(box[0] + box[2] * 0.3, box[1] + box[3] / 2);
  await page.mouse.down();
  await page.mouse.move(box[0] + box[2] * 0.5, box[1] + box[3] / 2, { steps: 5 });
  await page.mouse.up();
  await page.mouse.wheel(0, -200);
  await page.waitForTimeout(100);
  await page.click("#controls-angle button[data-act=reset]");

  check(errors.length === 0, `${label}: no console errors${errors.length ? ": " + errors.join(" | ") : ""}`);
  check(requests.length === 0, `${label}: no network requests${requests.length ? ": " + requests.join(", ") : ""}`);
  return page;
}

// Every text of an SVG figure inside its viewBox, as the browser lays it out (getBBox).
async function checkSvgTexts(svgPath, label) {
  const page = await context.newPage();
  await page.goto(pathToFileURL(svgPath).href, { waitUntil: "load" });
  const out = await page.evaluate(() => {
    const svg = document.documentElement;
    const vb = svg.viewBox.baseVal;
    const bad = [];
    const texts = [...document.querySelectorAll("text")];
    for (const t of texts) {
      const b = t.getBBox(), m = t.getCTM();
      const pts = [[b.x, b.y], [b.x + b.width, b.y + b.height]].map(([x, y]) => new DOMPoint(x, y).matrixTransform(m));
      const xs = pts.map((p) => p.x), ys = pts.map((p) => p.y);
      if (Math.min(...xs) < vb.x - 0.5 || Math.max(...xs) > vb.x + vb.width + 0.5 ||
          Math.min(...ys) < vb.y - 0.5 || Math.max(...ys) > vb.y + vb.height + 0.5) bad.push(t.textContent);
    }
    return { n: texts.length, bad };
  });
  check(out.n > 10 && out.bad.length === 0,
        `${label}: ${out.n} texts inside the viewBox${out.bad.length ? "; outside: " + out.bad.join(" | ") : ""}`);
  await page.close();
}

// The real walk of ../shared (left leg, Xsens): calibrated on itself, angles, gait, the report with
// every input; screenshots of the page as a user sees it (docs/report-screenshots with
// KNEEIMU_UPDATE_SCREENSHOT=1). Skipped where ../shared is absent.
async function realTrial() {
  const walk = process.env.KNEEIMU_SHARED_WALK || path.resolve(repo, "..", "shared", "data", "neura-walk-left");
  const thigh = path.join(walk, "S02-Trial-Walk-1-000_00B40C45.txt"), shank = path.join(walk, "S02-Trial-Walk-1-000_00B40C44.txt");
  if (!fs.existsSync(thigh) || !fs.existsSync(shank)) {
    console.log(`skip  real trial: ${walk} not found`);
    return;
  }
  const dir = path.join(artifacts, "real");
  fs.mkdirSync(dir, { recursive: true });
  const run = (args) => execFileSync(cli, args, { stdio: ["ignore", "ignore", "inherit"] });
  const f = (n) => path.join(dir, n);
  run(["calibrate", "--thigh", thigh, "--shank", shank, "-o", f("calibration.json")]);
  run(["angle", "--calibration", f("calibration.json"), "--thigh", thigh, "--shank", shank, "-o", f("angles.csv")]);
  run(["gait", "--angles", f("angles.csv"), "-o", f("gait.json")]);
  run(["report", "--angles", f("angles.csv"), "--gait", f("gait.json"), "--calibration", f("calibration.json"),
       "--side", "left", "--title", "S02-Trial-Walk-1", "-o", f("report.html")]);
  const page = await openReport(f("report.html"), f("gait.json"), "real");
  check((await page.textContent("h1")) === "Knee flexion report (left knee): S02-Trial-Walk-1", "real: heading names the side and the trial");
  const badge = await page.$eval(".verdict", (e) => ({ cls: e.className, text: e.textContent, value: e.dataset.value }));
  check(badge.cls === "verdict marginal" && badge.text === "good, near a limit" && badge.value === "good",
        `real: calibration badge '${badge.text}' (${badge.cls}): accepted, near a limit`);
  const trialEnd = JSON.parse(fs.readFileSync(f("gait.json"), "utf8")).angles.end_s;
  const windows = await page.$$eval("table.walk tr td:first-child", (els) => els.map((e) => e.textContent));
  check(windows.length > 0 && windows.every((w) => Number(w.split("\u2013")[1].trim().split(" ")[0]) <= trialEnd + 0.05),
        `real: walk windows within the ${trialEnd} s trial (${windows.join("; ")})`);
  const shots = path.join(artifacts, "real-shots");
  fs.mkdirSync(shots, { recursive: true });
  await page.setViewportSize({ width: 1100, height: 800 });
  await page.screenshot({ path: path.join(shots, "top.png") });
  for (const id of ["calibration", "gait", "walk-over-time"])
    await page.locator(`#${id}`).screenshot({ path: path.join(shots, `${id}.png`) });
  await page.close();
  for (const svg of ["report_angle.svg", "report_cycle.svg"]) {
    await checkSvgTexts(f(svg), `real ${svg}`);
    const p = await context.newPage();
    await p.setViewportSize({ width: 960, height: 420 });
    await p.goto(pathToFileURL(f(svg)).href, { waitUntil: "load" });
    await p.locator("svg").screenshot({ path: path.join(shots, svg.replace(".svg", ".png")) });  // the figure only
    await p.close();
  }
  if (process.env.KNEEIMU_UPDATE_SCREENSHOT === "1") {
    const to = path.join(repo, "docs", "report-screenshots");
    fs.mkdirSync(to, { recursive: true });
    for (const n of fs.readdirSync(shots)) fs.copyFileSync(path.join(shots, n), path.join(to, n));
    console.log(`copied the real trial's screenshots to ${to}`);
  }
}

try {
  const page = await openReport(path.join(demo, "report.html"), path.join(demo, "gait.json"), "demo", "report");
  // Print layout: controls hidden, a page break before each section; a PDF as artefact.
  await page.emulateMedia({ media: "print" });
  const hidden = await page.$$eval(".controls, nav.toc", (els) => els.every((e) => getComputedStyle(e).display === "none"));
  check(hidden, "print: controls hidden");
  const breaks = await page.$$eval("section", (els) => els.slice(1).every((e) => getComputedStyle(e).breakBefore === "page"));
  check(breaks, "print: page break before each section");
  await page.pdf({ path: path.join(artifacts, "report.pdf"), format: "A4", printBackground: true });
  check(fs.statSync(path.join(artifacts, "report.pdf")).size > 10000, "print: PDF written");
  await page.close();
  await openReport(path.join(demo, "both.html"), path.join(demo, "gait_both.json"), "both", "report-both");
  for (const f of ["report_angle.svg", "report_cycle.svg", "both_angle.svg", "both_cycle.svg"])
    await checkSvgTexts(path.join(demo, f), `demo ${f}`);
  await realTrial();
  if (process.env.KNEEIMU_UPDATE_SCREENSHOT === "1") {
    fs.copyFileSync(path.join(artifacts, "report.png"), path.join(repo, "docs", "report.png"));
    console.log("copied the screenshot to docs/report.png");
  }
} finally {
  await context.close();
  fs.rmSync(userDataDir, { recursive: true, force: true });
}
// Hostile inputs (issue 18): tests/browser/hostile.test.mjs, in its own process and folder.
{
  const h = spawnSync(process.execPath, [path.join(here, "hostile.test.mjs"), cli, path.join(artifacts, "hostile")],
                      { stdio: "inherit" });
  check(h.status === 0, `hostile inputs (hostile.test.mjs exit ${h.status})`);
}
console.log(`artefacts in ${artifacts}`);
if (failures) fatal(`${failures} check(s) failed`);
console.log("report.test: all checks passed");
