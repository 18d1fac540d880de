// Helpers of the browser tests: free ports, the real server with simulated drones, headless
// Debian Chromium through playwright-core, polling on conditions (never fixed sleeps), and
// pixel statistics of screenshots.
import { spawn } from 'node:child_process';
import { createServer } from 'node:net';
import { mkdirSync, createWriteStream, readFileSync, statSync } from 'node:fs';
import { join, resolve, extname } from 'node:path';
import http from 'node:http';
import { chromium } from 'playwright-core';

export const ROOT = resolve(process.env.SWARMDECK_ROOT ?? join(import.meta.dirname, '..', '..'));
export const TARGET = resolve(process.env.SWARMDECK_TARGET_DIR ?? join(ROOT, 'target'));
export const WEB_DIR = join(TARGET, 'web');
export const ARTEFACTS = join(TARGET, 'e2e');
mkdirSync(ARTEFACTS, { recursive: true });

export const CHROMIUM_FLAGS = [
  '--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
  '--disable-background-networking', '--disable-component-update', '--disable-sync',
];

/** A free TCP port on 127.0.0.1. */
export function freePort() {
  return new Promise((ok, fail) => {
    const srv = createServer();
    srv.unref();
    srv.on('error', fail);
    srv.listen(0, '127.0.0.1', () => {
      const { port } = srv.address();
      srv.close(() => ok(port));
    });
  });
}

/** Polls `fn` until it returns a truthy value; throws with `what` after `timeoutMs`. */
export async function waitFor(what, fn, { timeoutMs = 15000, intervalMs = 100 } = {}) {
  const deadline = Date.now() + timeoutMs;
  let last;
  for (;;) {
    try {
      last = await fn();
      if (last) return last;
    } catch (e) {
      last = e;
    }
    if (Date.now() > deadline) {
      throw new Error(`timed out after ${timeoutMs} ms waiting for ${what} (last: ${last instanceof Error ? last.message : JSON.stringify(last)})`);
    }
    await new Promise((r) => setTimeout(r, intervalMs));
  }
}

/**
 * The server binary. `cargo xtask test` sets `SWARMDECK_BIN` to a copy of the binary outside the
 * source tree, built with the console embedded; that copy serves the page with no `--web-dir`.
 */
export const SERVER_BIN = process.env.SWARMDECK_BIN ?? join(TARGET, 'debug', 'swarmdeck');
export const EMBEDDED_WEB = process.env.SWARMDECK_BIN !== undefined;

/**
 * Starts the server on `port` with `drones` simulated drones and `extra` arguments; resolves
 * when healthy. `banner()`
 * returns what it printed on stdout so far.
 */
export async function startServer(port, { drones = 4, log = 'server.log', extra = [] } = {}) {
  statSync(SERVER_BIN); // fails clearly when the server was not built
  const out = createWriteStream(join(ARTEFACTS, log), { flags: 'a' });
  const args = ['--listen', `127.0.0.1:${port}`, '--drones', String(drones), ...extra];
  if (!EMBEDDED_WEB) args.push('--web-dir', WEB_DIR);
  const child = spawn(SERVER_BIN, args, { stdio: ['ignore', 'pipe', 'pipe'] });
  let stdout = '';
  child.stdout.on('data', (chunk) => { stdout += chunk; });
  child.stdout.pipe(out);
  child.stderr.pipe(out);
  let exited = null;
  child.on('exit', (code, signal) => { exited = { code, signal }; });
  const base = `http://127.0.0.1:${port}`;
  await waitFor('the server to answer /api/v1/health', async () => {
    if (exited) throw new Error(`server exited early: ${JSON.stringify(exited)}`);
    const r = await fetch(`${base}/api/v1/health`);
    return r.ok && (await r.json()).status === 'ok';
  }, { timeoutMs: 30000 });
  return {
    base,
    child,
    banner: () => stdout,
    async stop() {
      if (exited) return;
      const gone = new Promise((r) => child.once('exit', r));
      child.kill('SIGTERM');
      const timer = setTimeout(() => child.kill('SIGKILL'), 5000);
      await gone;
      clearTimeout(timer);
    },
  };
}

/** GET a JSON document of the API. */
export async function api(base, path) {
  const r = await fetch(`${base}/api/v1${path}`);
  if (!r.ok) throw new Error(`GET ${path}: ${r.status}`);
  return r.json();
}

/** POST a command to the API. */
export async function post(base, path, body) {
  const r = await fetch(`${base}/api/v1${path}`, {
    method: 'POST',
    headers: { 'content-type': 'application/json' },
    body: JSON.stringify(body),
  });
  return { status: r.status, body: await r.json().catch(() => null) };
}

/** Headless Debian Chromium. */
export async function launch(extraArgs = []) {
  return chromium.launch({
    executablePath: process.env.CHROMIUM ?? '/usr/bin/chromium',
    headless: true,
    args: [...CHROMIUM_FLAGS, ...extraArgs],
  });
}

/** Pixel statistics of a PNG screenshot, decoded by the browser itself. `rect` limits the area. */
export async function pixelStats(page, png, rect = null, background = [19, 22, 28]) {
  return page.evaluate(async ({ b64, rect, background }) => {
    const img = new Image();
    img.src = `data:image/png;base64,${b64}`;
    await img.decode();
    const c = document.createElement('canvas');
    c.width = img.width;
    c.height = img.height;
    const ctx = c.getContext('2d');
    ctx.drawImage(img, 0, 0);
    const r = rect ?? { x: 0, y: 0, w: img.width, h: img.height };
    const x = Math.max(0, Math.round(r.x));
    const y = Math.max(0, Math.round(r.y));
    const w = Math.max(1, Math.min(img.width - x, Math.round(r.w)));
    const h = Math.max(1, Math.min(img.height - y, Math.round(r.h)));
    const data = ctx.getImageData(x, y, w, h).data;
    const colours = new Set();
    let nonBackground = 0;
    for (let i = 0; i < data.length; i += 4) {
      const d = Math.abs(data[i] - background[0]) + Math.abs(data[i + 1] - background[1]) + Math.abs(data[i + 2] - background[2]);
      if (d > 40) nonBackground++;
      colours.add((data[i] >> 3) << 10 | (data[i + 1] >> 3) << 5 | (data[i + 2] >> 3));
    }
    return { pixels: w * h, nonBackground, distinctColours: colours.size };
  }, { b64: png.toString('base64'), rect, background });
}

/** The console's state summary (from the WASM module's `debug_state`). */
export async function consoleState(page) {
  return page.evaluate(() => (window.swarmdeck ? JSON.parse(window.swarmdeck.debug_state()) : null));
}

/** Where a world point is on the page [CSS px], via the console's own camera. */
export async function project(page, p) {
  const xy = await page.evaluate(([x, y, z]) => Array.from(window.swarmdeck.debug_project(x, y, z)), p);
  if (xy.length !== 2) throw new Error(`point ${p} is not in view`);
  return { x: xy[0], y: xy[1] };
}

/** A static file server for `target/web` (bench mode needs no drone server). */
export function serveStatic(dir, port) {
  const types = { '.html': 'text/html', '.js': 'text/javascript', '.wasm': 'application/wasm', '.css': 'text/css', '.png': 'image/png' };
  const srv = http.createServer((req, res) => {
    const path = new URL(req.url, 'http://x').pathname.replace(/^\/+/, '') || 'index.html';
    if (path.includes('..')) { res.writeHead(400).end(); return; }
    try {
      const body = readFileSync(join(dir, path));
      res.writeHead(200, { 'content-type': types[extname(path)] ?? 'application/octet-stream' }).end(body);
    } catch {
      res.writeHead(404).end('not found');
    }
  });
  return new Promise((ok) => srv.listen(port, '127.0.0.1', () => ok(srv)));
}
