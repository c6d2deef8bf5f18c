// Drives a replay page in Debian's Chromium (headless, through playwright-core) for the
// browser test of crates/iorac-view/tests/browser.rs, which checks what this prints.
//
//   node test/drive.mjs --html FILE --seek T --page-shot PAGE.png --view-shot VIEW.png --plot-shot PLOT.png
//
// Opens FILE from disk (file://, as a user would), waits for the first rendered frame, moves
// the time slider to T, waits for the next frame and reads the scene graph; plays for 0.7 s
// and pauses; goes back to T and writes screenshots of the page, the 3D view and the plot.
// Prints one JSON object on stdout: the time to first frame (ms after navigation start), any
// page error or network request, the slider's time, how far playing moved the time, and
// every scene-graph object that
// carries userData.kind with its world matrix (and the start-up timings) (column-major, three.js order) and, for meshes,
// the world positions of its vertices (at most 64).
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { chromium } from 'playwright-core';

const args = Object.fromEntries(
  process.argv.slice(2).reduce((pairs, a, i, all) => (a.startsWith('--') ? [...pairs, [a.slice(2), all[i + 1]]] : pairs), []),
);
for (const key of ['html', 'seek', 'page-shot', 'view-shot', 'plot-shot']) {
  if (!args[key]) {
    console.error(`usage: node test/drive.mjs --html FILE --seek T --page-shot PNG --view-shot PNG --plot-shot PNG (missing --${key})`);
    process.exit(2);
  }
}
const profile = fs.mkdtempSync(path.join(os.tmpdir(), 'iorac-chromium-'));
const context = await chromium.launchPersistentContext(profile, {
  executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
  headless: true,
  viewport: { width: 1280, height: 800 },
  args: [
    '--headless', '--no-sandbox', '--disable-gpu', '--disable-background-networking',
    '--disable-component-update', '--disable-sync', '--no-first-run',
  ],
});
const errors = [];
const requests = [];
try {
  const page = await context.newPage();
  page.on('pageerror', (e) => errors.push(e.message));
  page.on('request', (r) => {
    const url = r.url();
    if (!url.startsWith('file:') && !url.startsWith('blob:') && !url.startsWith('data:')) requests.push(url);
  });
  await page.goto('file://' + path.resolve(args.html));
  await page.waitForFunction(() => window.ioracReplay && (window.ioracReplay.firstFrameMs || window.ioracReplay.error), null, { timeout: 60000 });
  const firstFrameMs = await page.evaluate(() => window.ioracReplay.firstFrameMs);
  const timings = await page.evaluate(() => window.ioracReplay.timings);
  const pageError = await page.evaluate(() => window.ioracReplay.error || null);
  // Move the slider as a user does: it fires 'input'.
  await page.locator('#time').fill(String(args.seek));
  await page.evaluate(() => new Promise((done) => requestAnimationFrame(() => requestAnimationFrame(done))));
  const result = await page.evaluate(() => {
    const R = window.ioracReplay;
    R.scene.updateMatrixWorld(true);
    const objects = [];
    R.scene.traverse((o) => {
      const u = o.userData;
      if (!u || !u.kind) return;
      const entry = { kind: u.kind, name: u.name ?? null, target: u.target ?? null, link: u.link ?? null, visual: u.visual ?? null, from: u.from ?? null, visible: o.visible, matrix: o.matrixWorld.elements.slice() };
      const p = o.isMesh && o.geometry && o.geometry.attributes.position;
      if (p) {
        entry.vertex_count = p.count;
        entry.vertices = [];
        const v = new o.position.constructor();
        for (let i = 0; i < Math.min(p.count, 64); i++) {
          v.fromBufferAttribute(p, i).applyMatrix4(o.matrixWorld);
          entry.vertices.push([v.x, v.y, v.z]);
        }
      }
      objects.push(entry);
    });
    return { time: R.time(), slider: Number(document.getElementById('time').value), objects };
  });
  // Play for a moment at 1x, then pause: the replay's time moves on.
  // The button toggles, and the replay pauses itself at its last frame: on a slow host
  // the 700 ms can outlast the rest of the replay, and a second click would then
  // restart it from the first frame. Click it again only while it still plays.
  await page.click('#play');
  await page.waitForTimeout(700);
  // (Checked and clicked in one task of the page, so the replay cannot end in between.)
  await page.evaluate(() => {
    const button = document.getElementById('play');
    if (button.getAttribute('aria-label') === 'pause') button.click();
  });
  const played = (await page.evaluate(() => window.ioracReplay.time())) - result.time;
  await page.evaluate((t) => window.ioracReplay.seek(t), result.time);
  await page.evaluate(() => new Promise((done) => requestAnimationFrame(() => requestAnimationFrame(done))));
  await page.screenshot({ path: args['page-shot'] });
  await page.locator('#plot').screenshot({ path: args['plot-shot'] });
  await page.locator('#scene').screenshot({ path: args['view-shot'] });
  process.stdout.write(JSON.stringify({ firstFrameMs, timings, pageError, errors, requests, played, ...result }) + '\n');
} finally {
  await context.close();
  fs.rmSync(profile, { recursive: true, force: true });
}
