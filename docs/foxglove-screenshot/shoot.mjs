// Open Lichtblick web (served on loopback) with a remote MCAP, wait for panels to render, save a PNG.
// Usage: [SHOT_PLAY_SECONDS=N] node shoot.mjs URL OUT.png [WAIT_SECONDS]
import puppeteer from "puppeteer-core";
const [url, out, waitArg] = process.argv.slice(2);
const waitS = Number(waitArg ?? 40);
const browser = await puppeteer.launch({
  executablePath: process.env.CHROMIUM ?? "/usr/bin/chromium",
  headless: true,
  defaultViewport: { width: 1600, height: 1000 },
  args: [
    "--no-sandbox", "--disable-dev-shm-usage", "--window-size=1600,1000",
    "--use-gl=angle", "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--ignore-gpu-blocklist",
    "--no-first-run", "--disable-background-networking", "--disable-component-update",
    "--disable-sync", "--disable-default-apps", "--metrics-recording-only",
    "--proxy-server=127.0.0.1:9",  // dead proxy: nothing but loopback (always bypassed) can be reached
  ],
});
const page = await browser.newPage();
page.on("console", (m) => { if (["error", "warn"].includes(m.type())) console.log(`[console.${m.type()}]`, m.text().slice(0, 300)); });
page.on("pageerror", (e) => console.log("[pageerror]", String(e).slice(0, 300)));
page.on("requestfailed", (r) => console.log("[requestfailed]", r.url().slice(0, 120), r.failure()?.errorText));
console.log("open", url);
await page.goto(url, { waitUntil: "domcontentloaded", timeout: 120000 });
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
// Dismiss any first-run dialogs / banners if present.
for (let i = 0; i < waitS; i += 5) {
  await sleep(5000);
  await page.evaluate(() => {
    for (const b of document.querySelectorAll("button")) {
      const t = (b.textContent || "").trim().toLowerCase();
      if (["close", "dismiss", "got it", "not now", "accept", "continue anyway"].includes(t)) b.click();
    }
    // Hide the left sidebar (panel settings), so the layout's panels get the whole window.
    document.querySelector('[data-testid="sidebar-close-left"]')?.click();
  });
  if (process.env.SHOT_PROGRESS) await page.screenshot({ path: out.replace(/\.png$/, `.t${i + 5}.png`) });
}
// Optionally play for a while from the seek point (markers sent as deltas build up; a seek only
// backfills each topic's last message), then pause and let the panels settle.
const playS = Number(process.env.SHOT_PLAY_SECONDS ?? 0);
if (playS > 0) {
  await page.click('[data-testid="play-button"]');
  console.log("playing", playS, "s");
  await sleep(playS * 1000);
  await page.click('[data-testid="play-button"]');
  await sleep(8000);
}
await page.screenshot({ path: out });
console.log("saved", out);
await browser.close();
