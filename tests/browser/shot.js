// Screenshots of the web player in headless Chromium (WebGL 2 on the SwiftShader software
// rasteriser): node shot.js CHROMIUM JOBS.json, JOBS = [{url, out, width, height}]. Prints one
// JSON line per job: {out, ready, error, frameIndex, console}. Exit 0 when every page drew.
"use strict";
const fs = require("fs");
const os = require("os");
const path = require("path");
const { chromium } = require("playwright-core");

// The controls as a viewer uses them: the page opened without #frame plays (its frame moves
// on); the button pauses it (the frame stays); the slider picks a frame; #frame=N by hash.
async function interact(page) {
  const frame = () => page.evaluate(() => window.burnbake.frameIndex);
  const out = { startedPlaying: await page.evaluate(() => window.burnbake.playing) };
  const first = await frame();
  await page.waitForFunction((f) => window.burnbake.frameIndex !== f, first, { timeout: 60000 });
  out.advanced = true;
  await page.click("#play");
  out.pausedAfterClick = !(await page.evaluate(() => window.burnbake.playing));
  const held = await frame();
  await page.waitForTimeout(500);
  out.heldWhilePaused = (await frame()) === held;
  out.label = await page.textContent("#label");
  await page.locator("#frame").fill("2");
  out.sliderFrame = await frame();
  // a frame past the last shows the last: the hash is followed after load too
  await page.evaluate(() => { location.hash = "frame=999999&size=" + location.hash.split("size=")[1]; });
  await page.waitForFunction(() => window.burnbake.frameIndex === window.burnbake.frameCount - 1,
                             null, { timeout: 60000 });
  out.hashFrame = await frame();
  return out;
}

async function main() {
  const [executablePath, jobsPath] = process.argv.slice(2);
  const jobs = JSON.parse(fs.readFileSync(jobsPath, "utf8"));
  const profile = fs.mkdtempSync(path.join(os.tmpdir(), "burnbake-chromium-"));
  const browser = await chromium.launchPersistentContext(profile, {
    executablePath,
    headless: true,
    args: ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
           "--disable-background-networking", "--disable-component-update", "--disable-sync",
           "--use-gl=angle", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
           "--allow-file-access-from-files"],
  });
  let ok = true;
  try {
    for (const job of jobs) {
      const page = await browser.newPage();
      await page.setViewportSize({ width: job.width, height: job.height + 80 });
      const console = [];
      page.on("console", (m) => console.push(m.text()));
      page.on("pageerror", (e) => console.push("pageerror: " + e.message));
      // nothing but the page itself may load: the player is self-contained
      await page.route((url) => !url.href.startsWith("file:"), (route) => {
        console.push("blocked request: " + route.request().url());
        return route.abort();
      });
      await page.goto(job.url);
      await page.waitForFunction(() => window.burnbake && (window.burnbake.ready || window.burnbake.error),
                                 null, { timeout: 120000 });
      const state = await page.evaluate(() => ({ ready: window.burnbake.ready, error: window.burnbake.error,
                                                 frameIndex: window.burnbake.frameIndex,
                                                 playing: window.burnbake.playing }));
      if (job.interact) Object.assign(state, await interact(page));
      await page.locator("#view").screenshot({ path: job.out });
      process.stdout.write(JSON.stringify(Object.assign({ out: job.out, console }, state)) + "\n");
      ok = ok && state.ready && !state.error;
      await page.close();
    }
  } finally {
    await browser.close();
    fs.rmSync(profile, { recursive: true, force: true });
  }
  process.exit(ok ? 0 : 1);
}

main().catch((e) => { process.stderr.write(String(e.stack || e) + "\n"); process.exit(2); });
