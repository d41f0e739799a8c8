// The pole-selection page in a real browser: headless Chromium from Debian's
// `chromium` package, driven by playwright-core (no downloaded browser).
// Starts the real server (BIANDAN_BIN) on port 0 with a fresh data directory.
import { test, before, after } from "node:test";
import assert from "node:assert/strict";
import { spawn } from "node:child_process";
import { mkdtempSync, mkdirSync } from "node:fs";
import { tmpdir } from "node:os";
import { join, dirname } from "node:path";
import { fileURLToPath } from "node:url";
import { chromium } from "playwright-core";

const here = dirname(fileURLToPath(import.meta.url));
const out = join(here, "..", "output");
mkdirSync(out, { recursive: true });
const bin = process.env.BIANDAN_BIN || join(here, "..", "..", "target", "debug", "biandan");
let server, base, browser;

before(async () => {
  const data = mkdtempSync(join(tmpdir(), "biandan-page-"));
  server = spawn(bin, ["serve", "--listen", "127.0.0.1:0", "--data-dir", data], { stdio: ["ignore", "pipe", "inherit"], env: { ...process.env, RUST_LOG: "warn" } });
  base = await new Promise((resolve, reject) => {
    let buf = "";
    const t = setTimeout(() => reject(new Error("server did not start")), 30000);
    server.stdout.on("data", (d) => {
      buf += d;
      const m = buf.match(/listening on (http:\/\/[0-9.:]+)/);
      if (m) { clearTimeout(t); resolve(m[1]); }
    });
  });
  browser = await chromium.launch({
    executablePath: process.env.CHROMIUM || "/usr/bin/chromium",
    args: ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update",
      "--no-first-run", "--disable-sync", "--disable-quic"],
    // playwright gives every launch a fresh, empty user-data-dir of its own
    headless: true,
  });
});

after(async () => {
  await browser?.close();
  server?.kill();
});

async function open(viewport = { width: 360, height: 780 }) {
  const page = await browser.newPage({ viewport });
  const seen = { requests: [], errors: [], bytes: 0 };
  page.on("request", (r) => seen.requests.push(r.url()));
  page.on("console", (m) => { if (m.type() === "error") seen.errors.push(m.text()); });
  page.on("pageerror", (e) => seen.errors.push(String(e)));
  page.on("response", async (r) => { try { seen.bytes += (await r.body()).length; } catch { /* redirects */ } });
  await page.goto(base + "/");
  return { page, seen };
}

test("a carrier checks a pole and sees the verdict and the drawing", async () => {
  const { page, seen } = await open();
  assert.equal(await page.title(), "biandan 扁担 — choose a carrying pole");
  await page.fill("#load_mass", "15");
  await page.fill("#height", "160");
  await page.selectOption("#species", "kao_zhu");
  await page.fill("#diameter", "32");
  await page.fill("#length", "3.2");
  await page.click("#go");
  await page.waitForSelector("#out:not([hidden])", { timeout: 30000 });
  await page.waitForFunction(() => document.querySelector("#verdict").textContent.length > 0);
  assert.equal(await page.textContent("#verdict"), "Good pole");
  const plain = await page.textContent("#plain");
  assert.match(plain, /work from [0-9.]+ m to [0-9.]+ m long/);
  assert.match(plain, /Tie each load [0-9.]+ m from your shoulder/);
  assert.ok(await page.$("#drawing svg polyline"), "the pole is drawn");
  const facts = await page.textContent("#facts");
  assert.match(facts, /Expected sag\s*[0-9]+ cm/);
  assert.match(facts, /Peak force on the shoulder\s*[0-9]+ N \(a rigid load: [0-9]+ N\)/);
  // usable at 360 px: nothing wider than the screen
  const wide = await page.evaluate(() => document.documentElement.scrollWidth);
  assert.ok(wide <= 360, `page is ${wide} px wide`);
  await page.screenshot({ path: join(out, "page.png"), fullPage: true });

  // switch to Chinese: the verdict and labels follow, species names in both scripts
  await page.click("#lang");
  assert.equal(await page.textContent("#verdict"), "扁担合适");
  assert.equal(await page.getAttribute("html", "lang"), "zh-Hans");
  assert.match(await page.textContent("label[for=load_mass]"), /货物重量/);
  const opts = await page.$$eval("#species option", (o) => o.map((x) => x.textContent));
  assert.ok(opts[0].includes("Kao Zhu") && opts[0].includes("篙竹") && opts[1].includes("毛竹"));
  await page.screenshot({ path: join(out, "page-zh.png"), fullPage: true });

  assert.deepEqual(seen.errors, [], "no console errors");
  for (const u of seen.requests) assert.ok(u.startsWith(base), `request left the origin: ${u}`);
  assert.ok(seen.bytes < 100 * 1024, `page weight ${seen.bytes} bytes`);
  await page.close();
});

test("a server validation error is shown next to its field", async () => {
  const { page, seen } = await open();
  await page.fill("#load_mass", "0");
  await page.click("#go");
  await page.waitForFunction(() => document.getElementById("e-load_mass").textContent.length > 0, null, { timeout: 30000 });
  assert.match(await page.textContent("#e-load_mass"), /must be/);
  assert.equal(await page.getAttribute("#load_mass", "aria-invalid"), "true");
  assert.equal(await page.isHidden("#out"), true);
  // fixing it clears the error
  await page.fill("#load_mass", "15");
  await page.click("#go");
  await page.waitForSelector("#out:not([hidden])", { timeout: 30000 });
  assert.equal(await page.textContent("#e-load_mass"), "");
  assert.deepEqual(seen.errors.filter((e) => !e.includes("422")), [], "no console errors but the expected 422");
  for (const u of seen.requests) assert.ok(u.startsWith(base), `request left the origin: ${u}`);
  await page.close();
});

test("every input has a label and the form works from the keyboard", async () => {
  const { page } = await open();
  const unlabelled = await page.$$eval("input,select", (els) => els.filter((e) => !document.querySelector(`label[for="${e.id}"]`)).map((e) => e.id));
  assert.deepEqual(unlabelled, []);
  const small = await page.$$eval("input,select,button", (els) => els.filter((e) => e.offsetParent && e.getBoundingClientRect().height < 44).map((e) => e.id));
  assert.deepEqual(small, [], "touch targets at least 44 px high");
  await page.focus("#length");
  await page.keyboard.press("Enter");
  await page.waitForSelector("#out:not([hidden])", { timeout: 30000 });
  assert.ok((await page.textContent("#verdict")).length > 0);
  await page.close();
});
