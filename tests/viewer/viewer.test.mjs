// Loads the live viewer from viewer_test_server in headless chromium, waits
// until the boxes of both feeds update, checks what the page shows and that
// it requested nothing outside the daemon, and saves a screenshot.
//   node viewer.test.mjs <viewer_test_server> <output dir>   (see run.sh)
import { spawn } from 'node:child_process';
import { mkdtempSync, rmSync, mkdirSync } from 'node:fs';
import { createRequire } from 'node:module';
import { tmpdir } from 'node:os';
import path from 'node:path';
import readline from 'node:readline';

const [serverBin, outDir] = process.argv.slice(2);
const require = createRequire(path.join(process.env.VIEWER_NODE_DIR || '.', 'package.json'));
const { chromium } = require('playwright-core');

let failures = 0;
function check(ok, what) {
  console.log(`${ok ? 'ok  ' : 'FAIL'} ${what}`);
  if (!ok) failures++;
}

function startServer() {
  const proc = spawn(serverBin, ['--seconds', '150', '--fps', '15'], { stdio: ['pipe', 'pipe', 'inherit'] });
  return new Promise((resolve, reject) => {
    const timer = setTimeout(() => reject(new Error('server printed no port within 10 s')), 10000);
    proc.on('exit', (code) => reject(new Error(`server exited with ${code}`)));
    readline.createInterface({ input: proc.stdout }).on('line', (line) => {
      const m = /^PORT (\d+)$/.exec(line);
      if (m) { clearTimeout(timer); resolve({ proc, port: Number(m[1]) }); }
    });
  });
}

const profile = mkdtempSync(path.join(tmpdir(), 'cuetrack-viewer-'));
let server, context;
try {
  server = await startServer();
  const origin = `http://127.0.0.1:${server.port}`;
  context = await chromium.launchPersistentContext(profile, {
    executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
    headless: true,
    args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
           '--disable-background-networking', '--disable-component-update', '--disable-sync'],
    viewport: { width: 1280, height: 720 },
    timeout: 60000,
  });
  const page = context.pages()[0] || await context.newPage();
  const foreign = [];
  const errors = [];
  page.on('request', (r) => {
    const u = r.url();
    if (!u.startsWith(origin + '/') && !u.startsWith(`ws://127.0.0.1:${server.port}/`)) foreign.push(u);
  });
  page.on('pageerror', (e) => errors.push(String(e)));
  page.on('console', (m) => { if (m.type() === 'error') errors.push(m.text()); });

  await page.goto(origin + '/', { waitUntil: 'load', timeout: 30000 });
  check((await page.title()) === 'cuetrack live', 'page title');

  const canvas = (feed) => `section[data-feed="${feed}"] canvas`;
  const drawn = (feed) => page.$eval(canvas(feed), (c) => ({
    frame: Number(c.dataset.frame), drawn: Number(c.dataset.drawn), tracks: Number(c.dataset.tracks),
    w: c.width, h: c.height,
  }));
  // Both feeds draw frames with tracks.
  for (const feed of ['synthetic', 'detections-only']) {
    await page.waitForFunction((sel) => {
      const c = document.querySelector(sel);
      return c && Number(c.dataset.drawn) >= 2 && Number(c.dataset.tracks) >= 1;
    }, canvas(feed), { timeout: 20000 });
  }
  const a = await drawn('synthetic');
  check(a.w === 640 && a.h === 360, `synthetic canvas is the source size (${a.w}x${a.h})`);
  const d = await drawn('detections-only');
  check(d.w === 768 && d.h === 576, `pixel-less canvas is the source size (${d.w}x${d.h})`);
  // The boxes keep updating: the frame number moves on.
  await page.waitForFunction(([sel, f]) => Number(document.querySelector(sel).dataset.frame) > f + 2,
                             [canvas('synthetic'), a.frame], { timeout: 10000 });
  const b = await drawn('synthetic');
  check(b.frame > a.frame && b.drawn > a.drawn, `frames advance (${a.frame} -> ${b.frame})`);

  // What is drawn: the JPEG (gradient) plus coloured boxes and labels.
  const pixels = await page.$eval(canvas('synthetic'), (c) => {
    const data = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
    const colours = new Set();
    for (let i = 0; i < data.length; i += 4 * 97) colours.add((data[i] >> 4) << 8 | (data[i + 1] >> 4) << 4 | (data[i + 2] >> 4));
    return colours.size;
  });
  check(pixels > 20, `synthetic canvas shows an image with boxes (${pixels} distinct colours)`);
  const stats = await page.$eval('section[data-feed="synthetic"] .stats', (e) => e.textContent);
  check(/frame \d+ +[\d.]+ Hz +latency [\d.]+ ms/.test(stats), `stats line: "${stats.split('\n')[0]}"`);
  const hz = Number(/([\d.]+) Hz/.exec(stats)?.[1]);
  check(hz > 10 && hz < 20, `pipeline rate shown (${hz} Hz, server runs 15)`);
  // Status from /api/sources reaches the badge.
  await page.waitForFunction(() => document.querySelector('section[data-feed="synthetic"] .badge')?.textContent === 'running',
                             null, { timeout: 10000 });
  check(true, 'feed badge shows running');
  check((await page.$eval('#conn', (e) => e.dataset.state)) === 'open', 'WebSocket open');

  mkdirSync(outDir, { recursive: true });
  const shot = path.join(outDir, 'viewer.png');
  await page.screenshot({ path: shot, fullPage: true });
  console.log(`screenshot: ${shot}`);

  check(foreign.length === 0, `no requests outside the daemon${foreign.length ? ': ' + foreign.join(', ') : ''}`);
  check(errors.length === 0, `no page errors${errors.length ? ': ' + errors.join('; ') : ''}`);
} catch (e) {
  console.log(`FAIL ${e.stack || e}`);
  failures++;
} finally {
  if (context) await context.close().catch(() => {});
  if (server) { server.proc.stdin.end(); server.proc.kill(); }
  rmSync(profile, { recursive: true, force: true });
}
console.log(failures ? `${failures} check(s) failed` : 'viewer browser test passed');
process.exit(failures ? 1 : 0);
