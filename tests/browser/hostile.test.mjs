// The report from hostile inputs, in a real browser (issue 18): every string field of gait.json and
// calibration.json, the column names of angles.csv, the file names and the title hold markup
// (<script>, <img onerror>, quotes, </script>, <!--). Checks in headless Chromium (Debian's
// /usr/bin/chromium, playwright-core) that no injected element or attribute exists, no injected
// script ran (a window flag), the hostile text is shown as text, and the charts are still drawn.
// A string where gait.json has a number, or a word none of its enums has, must be refused (exit 1,
// FILE: field named, no output).
// Last, the page's Content-Security-Policy is shown to block injected script by itself: markup
// inserted into a copy of a good report (as an escaping bug would) does not run.
//
//   node tests/browser/hostile.test.mjs KNEEIMU_CLI ARTIFACT_DIR
// Run by tests/browser/report.test.mjs (ctest report_browser) after its own checks.
import { execFileSync, spawnSync } from "node:child_process";
import fs from "node:fs";
import os from "node:os";
import path from "node:path";
import { pathToFileURL } from "node:url";

const [cli, artifacts] = process.argv.slice(2);
const chromiumPath = process.env.KNEEIMU_CHROMIUM || "/usr/bin/chromium";
let failures = 0;
function check(ok, what) {
  if (ok) console.log(`ok    ${what}`);
  else { failures++; console.log(`FAIL  ${what}`); }
}
if (!cli || !artifacts || !fs.existsSync(cli)) {
  console.error("usage: hostile.test.mjs KNEEIMU_CLI ARTIFACT_DIR");
  process.exit(1);
}
const { chromium } = await import("playwright-core");

// Payloads: each would set window.__pwned if it ran. No ',' (angles.csv header fields) and no
// '/' in the ones used in file names.
let n = 0;
const payload = () => {
  const i = ++n;
  const all = [
    `<script>window.__pwned=${i}</script>`,
    `<img src=x onerror="window.__pwned=${i}">`,
    `"><img src=x onerror=window.__pwned=${i}>`,
    `'><svg onload=window.__pwned=${i}>`,
    `</script><script>window.__pwned=${i}</script><!--`,
    `<!--<script>window.__pwned=${i}</script>-->`,
  ];
  return all[i % all.length];
};
const fileNamePayload = `x"'><img src=x onerror=window.__pwned=99>`;

fs.rmSync(artifacts, { recursive: true, force: true });
const dir = path.join(artifacts, "in");
fs.mkdirSync(dir, { recursive: true });
execFileSync(cli, ["demo", "-o", dir], { stdio: ["ignore", "ignore", "inherit"] });

// Every string in a JSON value (object keys too) replaced by a payload.
function poison(v) {
  if (typeof v === "string") return payload();
  if (Array.isArray(v)) return v.map(poison);
  if (v && typeof v === "object") {
    const o = {};
    for (const [k, x] of Object.entries(v)) o[k] = poison(x);
    o[payload()] = payload();
    return o;
  }
  return v;
}

// gait.json: the demo's, with an excluded stride, a stair bout and a second walk window added so
// that every table that shows a string exists; then every string poisoned.
const gait = JSON.parse(fs.readFileSync(path.join(dir, "gait.json"), "utf8"));
gait.excluded_strides = [{ bout: 0, start_s: 10.0, end_s: 10.4, reason: "stride_time_too_short" },
                         { bout: 0, start_s: 11.0, end_s: 13.9, reason: "missing_swing" }];
gait.excluded_stride_count = 2;
gait.stair_bouts = [{ type: "stair_ascent", start_s: 20, end_s: 25, stride_count: 4, peak_flexion_deg: 90,
                      peak_swing_flexion_deg: { mean: 88, sd: 2 } }];
gait.walk_over_time.windows.push({ ...gait.walk_over_time.windows[0], start_s: 63.1, end_s: 123.1 });
// gait.json's words (its enums) are read as enum values, so a poisoned one is refused (checked
// below): they get their original word back and every other string stays poisoned.
const wordFields = ["swing_polarity", "activity", "reason", "type", "heel_strike_rule", "side"];
function restoreWords(h, o) {
  if (Array.isArray(o)) o.forEach((x, i) => restoreWords(h[i], x));
  else if (o && typeof o === "object")
    for (const [k, v] of Object.entries(o)) {
      if (typeof v === "string" && wordFields.includes(k)) h[k] = v;
      else restoreWords(h[k], v);
    }
}
const hostileGait = poison(gait);
hostileGait.kneeimu_gait_version = 1;
restoreWords(hostileGait, gait);
const hostileGaitPath = path.join(dir, `gait_${fileNamePayload}.json`);
fs.writeFileSync(hostileGaitPath, JSON.stringify(hostileGait));

// calibration.json: every string poisoned (verdict, axis method, problems, sources, ...).
const cal = JSON.parse(fs.readFileSync(path.join(dir, "calibration.json"), "utf8"));
const hostileCal = poison(cal);
hostileCal.format = "kneeimu-calibration";
if (cal.side !== undefined) hostileCal.side = cal.side;  // a word, checked at load like gait.json's
hostileCal.quality.problems = [payload(), payload()];
const hostileCalPath = path.join(dir, `cal_${fileNamePayload}.json`);
fs.writeFileSync(hostileCalPath, JSON.stringify(hostileCal));

// angles.csv: an extra column whose name is a payload, in a file whose name is one.
const rows = fs.readFileSync(path.join(dir, "angles.csv"), "utf8").trimEnd().split("\n");
const hostileAngles = rows.map((r, i) => r + "," + (i ? "0" : `<img src=x onerror=window.__pwned=77>"'</script>`)).join("\n");
const hostileAnglesPath = path.join(dir, `angles_${fileNamePayload}.csv`);
fs.writeFileSync(hostileAnglesPath, hostileAngles + "\n");

const title = `</title></script><script>window.__pwned=55</script><img src=x onerror="window.__pwned=56">`;
const html = path.join(artifacts, "hostile.html");
const r = spawnSync(cli, ["report", "--angles", hostileAnglesPath, "--gait", hostileGaitPath, "--calibration", hostileCalPath,
                          "--title", title, "-o", html], { encoding: "utf8" });
check(r.status === 0, `report from hostile inputs written (exit ${r.status}${r.stderr ? ": " + r.stderr.trim() : ""})`);

// A string where gait.json has a number: refused, naming the file and the field, nothing written.
function setAt(obj, key, v) {
  const ks = key.split(".");
  let o = obj;
  for (const k of ks.slice(0, -1)) o = o[k];
  o[ks[ks.length - 1]] = v;
}
for (const key of ["excluded_stride_count", "walk_over_time.windows.0.end_s", "stride_time_s.mean", "cadence_steps_per_min",
                   "strides.0.stance_percent", "parameters.min_stride_s", "excluded_strides.0.end_s",
                   "sit_to_stand.repetition_count", "mean_curve_deg.5"]) {
  const g = structuredClone(gait);
  setAt(g, key, `<img src=x onerror=window.__pwned=1>`);
  const gp = path.join(dir, "wrong_type.json"), out = path.join(artifacts, "wrong", "r.html");
  fs.mkdirSync(path.dirname(out), { recursive: true });
  fs.writeFileSync(gp, JSON.stringify(g));
  const w = spawnSync(cli, ["report", "--angles", path.join(dir, "angles.csv"), "--gait", gp, "-o", out], { encoding: "utf8" });
  const field = key.replace(/\.(\d+)/g, "[$1]");  // load_gait_json names array elements in brackets
  check(w.status === 1 && w.stderr === `kneeimu: error: ${gp}: ${field}: expected a number\n` &&
        fs.readdirSync(path.dirname(out)).length === 0,
        `gait.json ${key} = a string: refused, naming the file and field (${w.stderr.trim()})`);
}

// A word of gait.json that no enum has (an exclusion reason, an activity, ...): refused the same way.
for (const key of ["excluded_strides.1.reason", "strides.0.activity", "stair_bouts.0.type", "swing_polarity"]) {
  const g = structuredClone(gait);
  const word = `<img src=x onerror=window.__pwned=1>`;
  setAt(g, key, word);
  const gp = path.join(dir, "wrong_word.json"), out = path.join(artifacts, "wrong", "r.html");
  fs.writeFileSync(gp, JSON.stringify(g));
  const w = spawnSync(cli, ["report", "--angles", path.join(dir, "angles.csv"), "--gait", gp, "-o", out], { encoding: "utf8" });
  const field = key.replace(/\.(\d+)/g, "[$1]");
  check(w.status === 1 && w.stderr === `kneeimu: error: ${gp}: ${field}: unknown word '${word}'\n` &&
        fs.readdirSync(path.dirname(out)).length === 0,
        `gait.json ${key} = an unknown word: refused, naming the file and field (${w.stderr.trim()})`);
}

const userDataDir = fs.mkdtempSync(path.join(os.tmpdir(), "kneeimu-chromium-"));
const context = await chromium.launchPersistentContext(userDataDir, {
  executablePath: chromiumPath, headless: true, chromiumSandbox: false,
  args: ["--no-sandbox", "--disable-gpu", "--no-first-run", "--disable-background-networking", "--disable-component-update"],
  viewport: { width: 1280, height: 900 },
});

async function inspect(file) {
  const page = await context.newPage();
  const errors = [];
  page.on("console", (m) => { if (m.type() === "error") errors.push(m.text()); });
  page.on("pageerror", (e) => errors.push(String(e)));
  await page.goto(pathToFileURL(file).href, { waitUntil: "load" });
  await page.waitForSelector("html[data-charts-ready]", { timeout: 15000 }).catch(() => {});
  await page.waitForTimeout(300);  // an injected onerror fires after the image failed to load
  const dom = await page.evaluate(() => {
    const attrs = [];
    for (const el of document.querySelectorAll("*"))
      for (const a of el.attributes) if (/^on/i.test(a.name)) attrs.push(`${el.tagName}[${a.name}]`);
    return {
      pwned: window.__pwned,
      scripts: [...document.scripts].map((s) => s.id || s.type || "inline"),
      imgs: document.querySelectorAll("img, svg, iframe, object, embed").length,
      attrs,
      charts: Number(document.documentElement.getAttribute("data-charts-ready") || 0),
      text: document.body.textContent,
      title: document.title,
      csp: document.querySelector('meta[http-equiv="Content-Security-Policy"]')?.content || "",
    };
  });
  await page.close();
  return { ...dom, errors };
}

try {
  if (r.status === 0) {
    const d = await inspect(html);
    check(d.pwned === undefined, `hostile: no injected script ran (window.__pwned ${d.pwned})`);
    check(d.scripts.length === 3, `hostile: only the page's 3 script elements (${d.scripts.join(", ")})`);
    check(d.imgs === 0, `hostile: no injected img/svg/iframe/object/embed (${d.imgs})`);
    check(d.attrs.length === 0, `hostile: no event-handler attributes (${d.attrs.join(", ")})`);
    check(d.charts >= 3, `hostile: charts drawn (${d.charts})`);
    check(d.errors.length === 0, `hostile: no console errors${d.errors.length ? ": " + d.errors.join(" | ") : ""}`);
    check(d.title.includes("</script><script>window.__pwned=55"), "hostile: the title is shown as text");
    for (const what of ["<script>window.__pwned=", "<img src=x onerror=", "</script><script>", fileNamePayload])
      check(d.text.includes(what), `hostile: '${what}' shown as text`);
    check(/default-src 'none'/.test(d.csp) && /script-src 'nonce-[0-9a-f]{32}'/.test(d.csp),
          `hostile: Content-Security-Policy (${d.csp})`);
  }

  // The CSP alone: injected markup in a copy of the demo's report (an escaping bug) does not run.
  const good = fs.readFileSync(path.join(dir, "report.html"), "utf8");
  const injected = good.replace("<h2>Knee flexion over time</h2>",
    `<h2>Knee flexion over time</h2><script>window.__pwned=1</script><img src=x onerror="window.__pwned=2">` +
    `<div onmouseover="window.__pwned=3" id="hover">x</div>`);
  const bug = path.join(artifacts, "escaping_bug.html");
  fs.writeFileSync(bug, injected);
  const page = await context.newPage();
  await page.goto(pathToFileURL(bug).href, { waitUntil: "load" });
  await page.waitForSelector("html[data-charts-ready]", { timeout: 15000 });
  await page.hover("#hover");
  await page.waitForTimeout(300);
  const pwned = await page.evaluate(() => window.__pwned);
  const charts = await page.evaluate(() => Number(document.documentElement.getAttribute("data-charts-ready")));
  check(pwned === undefined, `CSP: injected inline script and handlers blocked (window.__pwned ${pwned})`);
  check(charts >= 2, `CSP: the page's own scripts still run (${charts} charts)`);
  await page.close();
} finally {
  await context.close();
  fs.rmSync(userDataDir, { recursive: true, force: true });
}
if (failures) {
  console.error(`hostile.test: ${failures} check(s) failed`);
  process.exit(1);
}
console.log("hostile.test: all checks passed");
