// Browser test of the operator console in a real headless Chromium (playwright-core),
// against the real program: `motionhub run CONFIG --http 127.0.0.1:PORT` on the embedded
// demo's BVH take and synthetic people. The page loads from the hub, the skeletons move (two
// screenshots differ), a synthetic tracker added through the form appears, a transform
// change moves its skeleton (pixels), the playback timeline pauses, seeks (slider) and
// plays the BVH source (position reported by the hub, pose by pixels), the calibration
// panel shows a calibration's progress and verdict, the "hub unreachable" banner shows
// when the hub stops, and the page reconnects (with the added tracker restored from the
// config file the hub saved it to) when it comes back.
//   node browser_test.mjs --motionhub BIN --chromium /usr/bin/chromium --web WEB_DIR --out DIR
import { execFileSync, spawn } from 'node:child_process';
import { createRequire } from 'node:module';
import fs from 'node:fs';
import net from 'node:net';
import os from 'node:os';
import path from 'node:path';
import zlib from 'node:zlib';

const args = Object.fromEntries(process.argv.slice(2).reduce((acc, a, i, all) => (a.startsWith('--') ? [...acc, [a.slice(2), all[i + 1]]] : acc), []));
for (const k of ['web', 'motionhub', 'out']) if (args[k]) args[k] = path.resolve(args[k]);
const webDir = args.web;
const outDir = args.out || path.join(os.tmpdir(), 'mh-browser-test');
fs.mkdirSync(outDir, { recursive: true });

if (!fs.existsSync(path.join(webDir, 'node_modules', 'playwright-core'))) {
  console.log('SKIPPED: web/node_modules is missing (run scripts/setup_web.sh)');
  process.exit(0);
}
if (!fs.existsSync(path.join(webDir, 'dist', 'index.html'))) {
  console.log('SKIPPED: web/dist is not built (run scripts/setup_web.sh)');
  process.exit(0);
}
const require = createRequire(path.join(webDir, 'package.json'));
const { chromium } = require('playwright-core');

let failures = 0;
function check(ok, what) {
  console.log(`${ok ? 'ok  ' : 'FAIL'} ${what}`);
  if (!ok) failures++;
}

// ---- PNG decoding (8-bit RGB/RGBA, non-interlaced: what Chromium writes) ---------------
function decodePng(buf) {
  let pos = 8, width = 0, height = 0, colorType = 0;
  const idat = [];
  while (pos < buf.length) {
    const len = buf.readUInt32BE(pos), type = buf.toString('ascii', pos + 4, pos + 8);
    const data = buf.subarray(pos + 8, pos + 8 + len);
    if (type === 'IHDR') { width = data.readUInt32BE(0); height = data.readUInt32BE(4); colorType = data[9]; if (data[8] !== 8 || data[12] !== 0) throw new Error('unsupported PNG'); }
    else if (type === 'IDAT') idat.push(data);
    else if (type === 'IEND') break;
    pos += 12 + len;
  }
  const bpp = colorType === 6 ? 4 : colorType === 2 ? 3 : 0;
  if (!bpp) throw new Error(`unsupported PNG colour type ${colorType}`);
  const raw = zlib.inflateSync(Buffer.concat(idat));
  const stride = width * bpp, out = Buffer.alloc(width * height * 4);
  let prev = Buffer.alloc(stride);
  for (let y = 0; y < height; y++) {
    const f = raw[y * (stride + 1)], line = Buffer.from(raw.subarray(y * (stride + 1) + 1, (y + 1) * (stride + 1)));
    for (let x = 0; x < stride; x++) {
      const a = x >= bpp ? line[x - bpp] : 0, b = prev[x], c = x >= bpp ? prev[x - bpp] : 0;
      let v = line[x];
      if (f === 1) v += a; else if (f === 2) v += b; else if (f === 3) v += (a + b) >> 1;
      else if (f === 4) { const p = a + b - c, pa = Math.abs(p - a), pb = Math.abs(p - b), pc = Math.abs(p - c); v += pa <= pb && pa <= pc ? a : pb <= pc ? b : c; }
      line[x] = v & 0xff;
    }
    for (let x = 0; x < width; x++) {
      const o = (y * width + x) * 4;
      out[o] = line[x * bpp]; out[o + 1] = line[x * bpp + 1]; out[o + 2] = line[x * bpp + 2]; out[o + 3] = bpp === 4 ? line[x * bpp + 3] : 255;
    }
    prev = line;
  }
  return { width, height, data: out };
}

function differingPixels(a, b) {
  let n = 0;
  for (let i = 0; i < a.data.length; i += 4)
    if (Math.abs(a.data[i] - b.data[i]) + Math.abs(a.data[i + 1] - b.data[i + 1]) + Math.abs(a.data[i + 2] - b.data[i + 2]) > 60) n++;
  return n;
}

// Pixels within `tol` of a CSS colour "#rrggbb": their count and centroid.
function colorBlob(img, css, tol = 40) {
  const r = parseInt(css.slice(1, 3), 16), g = parseInt(css.slice(3, 5), 16), b = parseInt(css.slice(5, 7), 16);
  let n = 0, sx = 0, sy = 0;
  for (let y = 0; y < img.height; y++) for (let x = 0; x < img.width; x++) {
    const o = (y * img.width + x) * 4;
    if (Math.abs(img.data[o] - r) + Math.abs(img.data[o + 1] - g) + Math.abs(img.data[o + 2] - b) < tol) { n++; sx += x; sy += y; }
  }
  return { n, x: n ? sx / n : NaN, y: n ? sy / n : NaN };
}

// ---- hub process -------------------------------------------------------------------------
function freePort() {
  return new Promise((resolve, reject) => {
    const s = net.createServer();
    s.listen(0, '127.0.0.1', () => { const p = s.address().port; s.close(() => resolve(p)); });
    s.on('error', reject);
  });
}

// The hub's config: the embedded demo (`motionhub run --print-config`: a BVH take, found in
// the shipped data, and synthetic people) without its OSC output. API changes are saved
// into this file, so the restart at the end comes back with them.
const configFile = path.join(outDir, 'hub.toml');
fs.rmSync(`${configFile}.bak`, { force: true });
const demo = execFileSync(args.motionhub, ['run', '--print-config'], { encoding: 'utf8' });
const config = demo.replace(/^\[\[output\]\][^[]*/m, '');
if (config === demo || !config.includes('type = "bvh"')) throw new Error(`unexpected demo config:\n${demo}`);
fs.writeFileSync(configFile, `# written by tests/web/browser_test.mjs from the embedded demo\n${config}`);

function startHub(port) {
  const proc = spawn(args.motionhub, ['run', configFile, '--quiet', '--http', `127.0.0.1:${port}`, '--web-root', path.join(webDir, 'dist')], {
    stdio: ['ignore', 'pipe', 'pipe'],
    // A private state file: nothing of the user's is read or written.
    env: { ...process.env, MOTIONHUB_STATE_FILE: path.join(outDir, 'state.toml') },
  });
  const logFile = fs.createWriteStream(path.join(outDir, 'hub.log'), { flags: 'a' });
  proc.stdout.pipe(logFile); proc.stderr.pipe(logFile);
  return new Promise((resolve, reject) => {
    let buf = '';
    const timer = setTimeout(() => reject(new Error('hub did not start within 30 s')), 30000);
    // `motionhub run` prints "control server: http://..." once it listens.
    proc.stdout.on('data', (d) => { buf += d; if (buf.includes('control server: http')) { clearTimeout(timer); resolve(proc); } });
    proc.on('exit', (code) => { clearTimeout(timer); reject(new Error(`hub exited with ${code} (see ${path.join(outDir, 'hub.log')})`)); });
  });
}
function stopHub(proc) {
  return new Promise((resolve) => { if (proc.exitCode !== null) return resolve(); proc.once('exit', resolve); proc.kill('SIGTERM'); });
}

// ---- the test ------------------------------------------------------------------------------
const port = await freePort();
let hub = await startHub(port);
const url = `http://127.0.0.1:${port}/`;
const userDataDir = fs.mkdtempSync(path.join(os.tmpdir(), 'mh-chromium-'));
const context = await chromium.launchPersistentContext(userDataDir, {
  executablePath: args.chromium || '/usr/bin/chromium',
  headless: true,
  viewport: { width: 1400, height: 860 },
  args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run', '--disable-background-networking',
    '--disable-component-update', '--disable-sync', '--use-gl=swiftshader', '--enable-unsafe-swiftshader'],
});
const page = context.pages()[0] || await context.newPage();
page.on('pageerror', (e) => { console.log(`page error: ${e.message}`); failures++; });
const canvas = () => page.locator('#view canvas');
const shot = async (name) => decodePng(await canvas().screenshot({ path: path.join(outDir, name) }));
const frames = () => page.evaluate(() => Number(document.body.dataset.frames || 0));
// The hub's answer to GET `p`, fetched by the page (same origin, as the console does).
const getJson = (p) => page.evaluate(async (u) => (await fetch(u)).json(), p);
// Polls `pred` (async; Playwright's waitForFunction would take its promise as truthy) until it holds.
async function until(what, pred, timeout = 5000) {
  const end = Date.now() + timeout;
  for (;;) {
    if (await pred()) return;
    if (Date.now() > end) throw new Error(`timed out after ${timeout} ms waiting for ${what}`);
    await new Promise((r) => setTimeout(r, 50));
  }
}
const waitFrames = async (n) => { const f0 = await frames(); await page.waitForFunction((t) => Number(document.body.dataset.frames || 0) >= t, f0 + n, { timeout: 15000 }); };

try {
  await page.goto(url);
  await page.waitForFunction(() => document.body.dataset.connection === 'connected' && Number(document.body.dataset.frames || 0) > 5, null, { timeout: 20000 });
  check(true, 'page loads from the hub and receives live frames');
  await page.waitForSelector('li[data-id="1"]', { timeout: 10000 });
  await page.waitForSelector('li[data-id="2"]', { timeout: 10000 });
  check(await page.locator('li[data-testid="tracker"]').count() >= 2, 'tracker list shows the demo trackers');

  // 1. The demo's skeletons move.
  await waitFrames(3);
  const a = await shot('01-demo-a.png');
  await waitFrames(15);
  const b = await shot('02-demo-b.png');
  const moved = differingPixels(a, b);
  check(moved > 150, `demo skeletons move between screenshots (${moved} pixels differ)`);
  for (const id of [1, 2]) {
    const css = await page.locator(`li[data-id="${id}"] .swatch`).getAttribute('data-color');
    const blob = colorBlob(b, css);
    check(blob.n > 40, `tracker ${id}'s colour ${css} is drawn (${blob.n} pixels)`);
  }

  // 2. Add a synthetic tracker through the form.
  await page.click('[data-testid="add-tracker"]');
  await page.selectOption('[data-testid="add-type"]', 'synthetic');
  await page.fill('#add-form input[name="name"]', 'browser test person');
  await page.fill('#add-form input[name="id"]', '7');
  await page.fill('#p-people', '1');
  await page.selectOption('#p-motion', 'stand');
  await page.fill('#p-area', '0.1');
  await page.click('[data-testid="add-submit"]');
  await page.waitForSelector('li[data-id="7"]', { timeout: 10000 });
  const name7 = await page.locator('li[data-id="7"] .name').textContent();
  check(name7.includes('browser test person'), `added tracker appears in the list ("${name7}")`);
  const api7 = await getJson('/api/trackers/7');
  check(api7.type === 'synthetic' && api7.params.people === 1 && api7.params.motion === 'stand', 'hub has the tracker with the form\'s parameters');

  // 3. A transform change moves its skeleton: show only tracker 7, shift it 2.5 m in x.
  for (const id of [1, 2]) await page.uncheck(`li[data-id="${id}"] input[data-action="visible"]`);
  await page.click('li[data-id="7"] .name');
  await page.waitForSelector('[data-testid="tf-position-x"]');
  const css7 = await page.locator('li[data-id="7"] .swatch').getAttribute('data-color');
  await page.waitForFunction(() => window.__mh.view.skeletonKeys().some((k) => k.startsWith('7:')), null, { timeout: 10000 });
  await waitFrames(5);
  const before = colorBlob(await shot('03-transform-before.png'), css7);
  await page.fill('[data-testid="tf-position-x"]', '2.5');
  await until('the hub to have the new transform', async () => (await getJson('/api/trackers/7')).transform.position[0] === 2.5, 10000);
  await waitFrames(10);
  const after = colorBlob(await shot('04-transform-after.png'), css7);
  check(before.n > 40 && after.n > 40, `tracker 7 visible before and after (${before.n}, ${after.n} pixels)`);
  check(after.x - before.x > 40, `its skeleton moved right on screen (${before.x.toFixed(0)} -> ${after.x.toFixed(0)} px)`);

  // 4. The playback timeline on the BVH source (tracker 1, shown alone): pause, seek with
  //    the slider, play; positions as the hub reports them, the pose by pixels.
  await page.check('li[data-id="1"] input[data-action="visible"]');
  await page.uncheck('li[data-id="7"] input[data-action="visible"]');
  await page.waitForSelector('[data-testid="timeline"][data-sources="1"]', { timeout: 10000 });
  const playback = async () => (await getJson('/api/playback')).trackers.find((t) => t.id === 1).playback;
  const css1 = await page.locator('li[data-id="1"] .swatch').getAttribute('data-color');
  check(!(await playback()).paused && (await page.getAttribute('[data-testid="pb-toggle"]', 'data-state')) === 'playing', 'timeline shows the BVH source playing');
  await page.click('[data-testid="pb-toggle"]');
  await until('the source to pause', async () => (await playback()).paused);
  await page.waitForSelector('[data-testid="pb-toggle"][data-state="paused"]', { timeout: 5000 });
  await waitFrames(5);
  const heldA = await shot('08-paused-a.png');
  const posA = (await playback()).position_s;
  await waitFrames(15);
  const heldB = await shot('09-paused-b.png');
  const pb0 = await playback();
  const still = differingPixels(heldA, heldB), blob1 = colorBlob(heldB, css1);
  check(pb0.paused && pb0.position_s === posA, `pause holds the position (${posA.toFixed(3)} s)`);
  check(blob1.n > 40 && still < 20, `paused skeleton drawn and still (${blob1.n} pixels in its colour, ${still} differ)`);

  // Seek: click the slider's track far from the current position.
  const [r0, r1] = pb0.range_s;
  const aim = (posA - r0) / (r1 - r0) < 0.5 ? 0.8 : 0.2;
  const box = await page.locator('[data-testid="pb-seek"]').boundingBox();
  await page.mouse.click(box.x + box.width * aim, box.y + box.height / 2);
  const fraction = Number(await page.inputValue('[data-testid="pb-seek"]')) / 1000;
  const want = r0 + fraction * (r1 - r0);
  check(Math.abs(fraction - aim) < 0.1, `slider took the click (${fraction.toFixed(3)}, aimed at ${aim})`);
  await until('the source to be at the sought time', async () => Math.abs((await playback()).position_s - want) < 0.05);
  const pb1 = await playback();
  check(pb1.paused && Math.abs(pb1.position_s - want) < 0.05, `hub reports the sought position ${pb1.position_s.toFixed(3)} s (wanted ${want.toFixed(3)} s), still paused`);
  await page.waitForFunction((w) => Math.abs(Number(document.querySelector('[data-testid="pb-time"]').dataset.position) - w) < 0.05, want, { timeout: 5000 });
  check(true, `timeline shows it: "${await page.textContent('[data-testid="pb-time"]')}"`);
  await waitFrames(10);
  const sought = await shot('10-sought.png');
  const posed = differingPixels(heldB, sought);
  check(colorBlob(sought, css1).n > 40 && posed > 100, `the skeleton shows the sought pose (${posed} pixels differ)`);

  // Play: the hub's position and the timeline move on from there.
  await page.click('[data-testid="pb-toggle"]');
  await until('the source to play on', async () => { const p = await playback(); return !p.paused && p.position_s > want + 0.3; });
  const shown = Number(await page.getAttribute('[data-testid="pb-time"]', 'data-position'));
  check(shown > want + 0.2, `playing again: the timeline advances (${want.toFixed(2)} -> ${shown.toFixed(2)} s)`);
  await page.screenshot({ path: path.join(outDir, '11-timeline-page.png') });

  // 5. Calibration panel against the hub's calibration: pick reference and target, start,
  //    live progress, then the result's quality (these two trackers see different people,
  //    so "solved" is not expected; the panel must show whichever verdict the hub gives).
  await page.selectOption('[data-testid="calib-reference"]', '2');
  await page.selectOption('[data-testid="calib-target"]', '7');
  await page.fill('#calibration input[name="seconds"]', '2');
  await page.click('[data-testid="calib-start"]');
  await page.waitForSelector('#calibration[data-state="collecting"]', { timeout: 5000 });
  await page.waitForFunction(() => Number(document.querySelector('[data-testid="calib-progress"]').value) > 0, null, { timeout: 5000 });
  check(true, `calibration progress shows: "${await page.textContent('[data-testid="calib-state"]')}"`);
  await page.waitForSelector('#calibration[data-state="solved"], #calibration[data-state="failed"]', { timeout: 10000 });
  const verdict = await page.textContent('[data-testid="calib-quality"]');
  const calib = await getJson('/api/calibration');
  const applyEnabled = await page.isEnabled('[data-testid="calib-apply"]');
  check(verdict.length > 0 && applyEnabled === calib.result.solved, `calibration result and quality shown ("${verdict}"; apply ${applyEnabled ? 'enabled' : 'disabled'} for solved=${calib.result.solved})`);
  await page.click('[data-testid="calib-cancel"]');
  await page.waitForSelector('#calibration[data-state="idle"]', { timeout: 5000 });

  // 6. Hub stops: the banner shows; hub returns: the page reconnects with tracker 7 restored.
  await stopHub(hub);
  await page.waitForSelector('[data-testid="banner"]:not(.hidden)', { timeout: 10000 });
  const banner = decodePng(await page.locator('[data-testid="banner"]').screenshot({ path: path.join(outDir, '05-banner.png') }));
  const red = colorBlob(banner, '#ff5c5c', 30);
  check(red.n > banner.width * banner.height * 0.5, `"hub unreachable" banner is shown (${(100 * red.n / (banner.width * banner.height)).toFixed(0)}% banner red)`);
  await page.screenshot({ path: path.join(outDir, '06-unreachable-page.png') });
  hub = await startHub(port);
  await page.waitForSelector('[data-testid="banner"].hidden', { state: 'attached', timeout: 15000 });
  await page.waitForSelector('li[data-id="7"]', { timeout: 10000 });
  check(true, 'page reconnects after the hub restarts and the added tracker is back (persisted)');
  await page.screenshot({ path: path.join(outDir, '07-reconnected.png') });
} catch (e) {
  console.log(`FAIL ${e.stack || e}`);
  failures++;
  await page.screenshot({ path: path.join(outDir, 'failure.png') }).catch(() => {});
} finally {
  await context.close().catch(() => {});
  await stopHub(hub);
  fs.rmSync(userDataDir, { recursive: true, force: true });
}
console.log(failures ? `${failures} check(s) failed; screenshots in ${outDir}` : `all checks passed; screenshots in ${outDir}`);
process.exit(failures ? 1 : 0);
