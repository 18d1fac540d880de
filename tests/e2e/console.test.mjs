// The console end to end: headless Chromium (WebGL2 path) against the real `swarmdeck`
// server with 4 simulated drones on a free port. Every wait is on a condition.
import { describe, before, after, test } from 'node:test';
import assert from 'node:assert/strict';
import { copyFileSync, mkdtempSync, readdirSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import {
  ARTEFACTS, EMBEDDED_WEB, ROOT, api, post, consoleState, freePort, launch, pixelStats, project, startServer, waitFor,
} from './lib.mjs';

const DRONES = 4;
let port;
let server;
let browser;
let page;
const consoleLines = [];

const shot = async (name) => {
  const path = join(ARTEFACTS, `${name}.png`);
  const png = await page.screenshot({ path });
  return { png, path };
};

// page.mouse.click takes no modifiers: hold the key on the keyboard around the click.
const modClick = async (key, p) => {
  await page.keyboard.down(key);
  await page.mouse.click(p.x, p.y);
  await page.keyboard.up(key);
};
const altClick = (p) => modClick('Alt', p);
const shiftClick = (p) => modClick('Shift', p);

// The part of the canvas no panel covers (1280×800 viewport).
const inView = (p) => p.x > 420 && p.x < 990 && p.y > 60 && p.y < 560;

const drones = () => api(server.base, '/drones');
const horizontal = (a, b) => Math.hypot(a[0] - b[0], a[1] - b[1]);

/**
 * The first floor point `from + [dx, dy]` (of `offsets`) that is inside the geofence `g` (with
 * 0.2 m to spare), in the open view, and drawn at least 40 px from every drone of `list`, or null.
 */
const clearFloorSpot = async (from, offsets, list, g) => {
  for (const [dx, dy] of offsets) {
    const t = [from[0] + dx, from[1] + dy, 0];
    if (t[0] < g.min_m[0] + 0.2 || t[0] > g.max_m[0] - 0.2 || t[1] < g.min_m[1] + 0.2 || t[1] > g.max_m[1] - 0.2) continue;
    const pt = await project(page, t);
    let clear = inView(pt);
    for (const o of list) {
      const po = await project(page, o.position_m);
      if (Math.hypot(po.x - pt.x, po.y - pt.y) < 40) clear = false;
    }
    if (clear) return t;
  }
  return null;
};

// A fake standard-mapping gamepad whose state the test sets in window.__pad; real Gamepad and
// GamepadButton prototypes, as the WASM side checks them.
const FAKE_PAD = () => {
  window.__pad = { axes: [0, 0, 0, 0], buttons: new Array(17).fill(false) };
  const make = () => {
    const buttons = window.__pad.buttons.map((p) => Object.create(GamepadButton.prototype, {
      pressed: { get: () => p }, touched: { get: () => p }, value: { get: () => (p ? 1 : 0) },
    }));
    return Object.create(Gamepad.prototype, {
      id: { get: () => 'Fake standard pad (e2e)' },
      index: { get: () => 0 },
      connected: { get: () => true },
      mapping: { get: () => 'standard' },
      timestamp: { get: () => performance.now() },
      axes: { get: () => window.__pad.axes.slice() },
      buttons: { get: () => buttons },
    });
  };
  Object.defineProperty(Navigator.prototype, 'getGamepads', { value: () => [make(), null, null, null], configurable: true });
};

describe('console against the real server', () => {
  before(async () => {
    port = await freePort();
    server = await startServer(port, { drones: DRONES });
    browser = await launch();
    page = await browser.newPage({ viewport: { width: 1280, height: 800 } });
    page.on('console', (m) => consoleLines.push(`${m.type()}: ${m.text()}`));
    page.on('pageerror', (e) => consoleLines.push(`pageerror: ${e.message}`));
    await page.addInitScript(FAKE_PAD);
    await page.goto(`${server.base}/?backend=gl`);
    await page.waitForSelector('#view[data-ready="true"]', { timeout: 60000 });
    await waitFor('telemetry in the page', async () => (await consoleState(page))?.telemetry_frames > 5);
  });

  after(async () => {
    if (page) await shot('last').catch(() => {});
    await browser?.close();
    await server?.stop();
    if (consoleLines.some((l) => l.includes('panicked') || l.startsWith('pageerror'))) {
      console.log(consoleLines.join('\n'));
    }
  });

  test('the page renders the scene with WebGL2', async () => {
    if (EMBEDDED_WEB) {
      // A copy of the binary outside the source tree, without --web-dir: the page is its own.
      assert.match(server.banner(), /web console embedded in the binary/);
      // The WASM goes out gzipped to a client that accepts it, and unpacks to a WASM module.
      const r = await fetch(`${server.base}/pkg/swarmdeck_web_bg.wasm`, { headers: { 'accept-encoding': 'gzip' } });
      assert.equal(r.status, 200);
      assert.equal(r.headers.get('content-encoding'), 'gzip');
      assert.equal(r.headers.get('content-type'), 'application/wasm');
      const wasm = new Uint8Array(await r.arrayBuffer());
      assert.deepEqual([...wasm.slice(0, 4)], [0, 0x61, 0x73, 0x6d]);
    }
    assert.equal(await page.getAttribute('#view', 'data-backend'), 'WebGL2');
    const { png } = await shot('01-rendered');
    // The middle of the canvas, below the top bar and between the panels: grid, fence, drones.
    const stats = await pixelStats(page, png, { x: 420, y: 60, w: 560, h: 480 });
    assert.ok(stats.nonBackground > 2000, `only ${stats.nonBackground} drawn pixels`);
    assert.ok(stats.distinctColours > 20, `only ${stats.distinctColours} colours`);
    // A drone is drawn where the API says it is.
    const d = (await drones())[0];
    const at = await project(page, d.position_m);
    const around = await pixelStats(page, png, { x: at.x - 6, y: at.y - 6, w: 12, h: 12 });
    assert.ok(around.nonBackground > 10, `nothing drawn at drone ${d.id} (${JSON.stringify(at)})`);
  });

  test('the drone list matches GET /api/v1/drones', async () => {
    const list = await drones();
    assert.equal(list.length, DRONES);
    const want = list.map((d) => String(d.id)).sort();
    await waitFor('the table rows', async () => {
      const ids = await page.$$eval('#drone-rows tr[data-id]', (rows) => rows.map((r) => r.dataset.id).sort());
      return JSON.stringify(ids) === JSON.stringify(want);
    });
    for (const d of list) {
      const name = await page.textContent(`#drone-${d.id} button`);
      assert.equal(name.trim(), d.name);
    }
    // Every row on screen is filled in (rows are refreshed while they are visible).
    await waitFor('every row to show its state and battery', async () => {
      const cells = await page.$$eval('#drone-rows tr[data-id]', (rows) => rows.map((r) => [r.querySelector('.st').textContent, r.querySelector('.bat').textContent]));
      return cells.length === DRONES && cells.every(([st, bat]) => st.length > 0 && Number(bat) > 3);
    });
  });

  test('take off all makes every drone rise, in the API and in the view', async () => {
    const before = await drones();
    await page.getByRole('button', { name: 'Take off all' }).click();
    const up = await waitFor('every drone above 0.3 m', async () => {
      const list = await drones();
      return list.every((d) => d.position_m[2] > 0.3) && list;
    }, { timeoutMs: 30000 });
    // In the view: the drone is drawn at its new, higher place, above where it stood.
    await waitFor('the table to show them airborne', async () => {
      const st = await page.$$eval('#drone-rows tr[data-id] td.st', (c) => c.map((x) => x.textContent));
      return st.length === DRONES && st.every((s) => s === 'flying' || s === 'taking off');
    }, { timeoutMs: 20000 });
    const { png } = await shot('02-took-off');
    const d = up[0];
    const ground = before.find((b) => b.id === d.id).position_m;
    const pAir = await project(page, (await drones()).find((x) => x.id === d.id).position_m);
    const pGround = await project(page, ground);
    assert.ok(pAir.y < pGround.y - 10, 'the raised drone is drawn higher on screen');
    const around = await pixelStats(page, png, { x: pAir.x - 6, y: pAir.y - 6, w: 12, h: 12 });
    assert.ok(around.nonBackground > 10, 'a drone is drawn at its raised position');
  });

  test('waypoints outside the geofence are refused in the page; inside ones are listed', async () => {
    const scene = await api(server.base, '/scene');
    const g = scene.geofence;
    // A floor point just outside the fence, in front of the camera.
    const outside = await project(page, [g.max_m[0] + 0.6, (g.min_m[1] + g.max_m[1]) / 2, 0]);
    await altClick(outside);
    await page.waitForSelector('#message[data-visible="true"]');
    assert.match(await page.textContent('#message'), /outside the geofence/);
    assert.equal(await page.locator('#wp-list li').count(), 0);
    const wp = [(g.min_m[0] + g.max_m[0]) / 2 - 0.4, (g.min_m[1] + g.max_m[1]) / 2 + 0.3, 0];
    const inside = await project(page, wp);
    assert.ok(inView(inside), `waypoint spot ${JSON.stringify(inside)} is not in the open view`);
    await altClick(inside);
    await waitFor('one waypoint in the list', async () => (await page.locator('#wp-list li').count()) === 1);
    const st = await consoleState(page);
    assert.equal(st.waypoints.length, 1);
    assert.ok(horizontal(st.waypoints[0], wp) < 0.05);
    // Shift-click on open floor appends the next one (a drone under the cursor would be selected
    // instead, so pick a spot no drone is drawn near).
    const second = await clearFloorSpot(wp, [[0.8, -0.3], [0.8, 0.3], [0.4, -0.6], [-0.2, -0.6]], await drones(), g);
    assert.ok(second, 'found a clear floor spot for the second waypoint');
    const before = (await consoleState(page)).selected;
    await shiftClick(await project(page, second));
    await waitFor('two waypoints in the list', async () => (await page.locator('#wp-list li').count()) === 2);
    const st2 = await consoleState(page);
    assert.ok(horizontal(st2.waypoints[1], second) < 0.05, `second waypoint ${JSON.stringify(st2.waypoints[1])}`);
    assert.deepEqual(st2.selected, before, 'the selection is unchanged');
    await page.getByRole('button', { name: 'Clear waypoints' }).click();
    await waitFor('the list emptied', async () => (await page.locator('#wp-list li').count()) === 0);
  });

  test('a floor click sends the selected drone near where it was clicked', async () => {
    const list = await drones();
    const d = list[0];
    const at = await project(page, d.position_m);
    await page.mouse.click(at.x, at.y);
    await waitFor('the drone to be selected', async () => JSON.stringify((await consoleState(page)).selected) === JSON.stringify([d.id]));
    const scene = await api(server.base, '/scene');
    const g = scene.geofence;
    // A floor point inside the fence away from every drone (on screen and in the world).
    const target = await clearFloorSpot(d.position_m, [[0.8, 0.6], [-0.8, 0.6], [0.8, -0.6], [-0.8, -0.6], [0, 1], [1, 0]], list, g);
    assert.ok(target, 'found a clear floor point');
    const pt = await project(page, target);
    await page.mouse.click(pt.x, pt.y);
    await waitFor(`drone ${d.id} near ${target}`, async () => {
      const now = (await drones()).find((x) => x.id === d.id);
      return horizontal(now.position_m, target) < 0.2;
    }, { timeoutMs: 30000 });
    const others = (await drones()).filter((x) => x.id !== d.id);
    for (const o of others) {
      const was = list.find((x) => x.id === o.id);
      assert.ok(horizontal(o.position_m, was.position_m) < 0.2, `drone ${o.id} stayed`);
    }
  });

  test('a fake gamepad moves the selected drone', async () => {
    const st = await consoleState(page);
    assert.equal(st.selected.length, 1);
    const id = st.selected[0];
    const start = (await drones()).find((x) => x.id === id).position_m;
    // Left stick fully forward (up is negative on a pad).
    await page.evaluate(() => { window.__pad.axes = [0, -1, 0, 0]; });
    await waitFor('the pad indicator', async () => (await page.getAttribute('#pad-status', 'data-active')) === 'true');
    const moved = await waitFor('the drone to move 0.4 m', async () => {
      const now = (await drones()).find((x) => x.id === id).position_m;
      return horizontal(now, start) > 0.4 && now;
    }, { timeoutMs: 20000 });
    await page.evaluate(() => { window.__pad.axes = [0, 0, 0, 0]; });
    // Forward is away from the eye: heading camera_yaw + π.
    const yaw = st.camera_yaw_rad;
    const fwd = [-Math.cos(yaw), -Math.sin(yaw)];
    const along = (moved[0] - start[0]) * fwd[0] + (moved[1] - start[1]) * fwd[1];
    assert.ok(along > 0.3, `moved ${along.toFixed(2)} m along the camera's forward`);
    await waitFor('the pad indicator to go idle', async () => (await page.getAttribute('#pad-status', 'data-active')) === 'false');
    // The console flying the swarm, for the README.
    const { path } = await shot('03-flying');
    copyFileSync(path, join(ROOT, 'docs', 'screenshot.png'));
  });

  test('the keyboard flies the selected drone too', async () => {
    const id = (await consoleState(page)).selected[0];
    const start = (await drones()).find((x) => x.id === id).position_m;
    await page.focus('#view');
    await page.keyboard.down('KeyR'); // up
    await waitFor('the key to show in the pad indicator', async () => (await page.getAttribute('#pad-status', 'data-active')) === 'true');
    await waitFor('the drone to climb 0.25 m', async () => {
      const now = (await drones()).find((x) => x.id === id).position_m;
      return now[2] - start[2] > 0.25;
    }, { timeoutMs: 20000 });
    await page.keyboard.up('KeyR');
    await waitFor('the indicator to go idle', async () => (await page.getAttribute('#pad-status', 'data-active')) === 'false');
    // Released, the drone comes to a stop (where the setpoint stopped).
    let prev = null;
    await waitFor('the drone to hold its height', async () => {
      const z = (await drones()).find((x) => x.id === id).position_m[2];
      const still = prev !== null && Math.abs(z - prev) < 0.01;
      prev = z;
      return still;
    }, { timeoutMs: 20000, intervalMs: 500 });
  });

  test('a ctrl-drag box selects every drone inside it', async () => {
    const list = await drones();
    const pts = await Promise.all(list.map((d) => project(page, d.position_m)));
    const m = 40; // [px] around the outermost drones
    const box = {
      x0: Math.min(...pts.map((p) => p.x)) - m, y0: Math.min(...pts.map((p) => p.y)) - m,
      x1: Math.max(...pts.map((p) => p.x)) + m, y1: Math.max(...pts.map((p) => p.y)) + m,
    };
    assert.ok(inView({ x: box.x0, y: box.y0 }) && inView({ x: box.x1, y: box.y1 }), `box ${JSON.stringify(box)} is not in the open view`);
    await page.keyboard.down('Control');
    await page.mouse.move(box.x0, box.y0);
    await page.mouse.down();
    await page.mouse.move((box.x0 + box.x1) / 2, (box.y0 + box.y1) / 2, { steps: 4 });
    await page.mouse.move(box.x1, box.y1, { steps: 4 });
    await page.mouse.up();
    await page.keyboard.up('Control');
    const want = list.map((d) => d.id).sort((a, b) => a - b);
    let sel = [];
    await waitFor('every drone selected', async () => {
      sel = [...(await consoleState(page)).selected].sort((a, b) => a - b);
      return JSON.stringify(sel) === JSON.stringify(want);
    }).catch((e) => {
      throw new Error(`${e.message}: selected ${JSON.stringify(sel)}, drones at ${JSON.stringify(pts)}, box ${JSON.stringify(box)}`);
    });
  });

  test('the emergency stop button stops every drone', async () => {
    await page.getByRole('button', { name: 'EMERGENCY STOP' }).click();
    await waitFor('every drone emergency-stopped on the ground', async () => {
      const list = await drones();
      return list.every((d) => d.status === 'emergency_stop' && d.position_m[2] < 0.1);
    }, { timeoutMs: 20000 });
    await waitFor('the table to show it', async () => {
      const st = await page.$$eval('#drone-rows tr[data-id] td.st', (c) => c.map((x) => x.textContent));
      return st.every((s) => s === 'emergency stop');
    });
    await shot('04-stopped');
  });

  test('the console reconnects after a server restart', async () => {
    const framesBefore = (await consoleState(page)).telemetry_frames;
    await server.stop();
    await page.waitForSelector('#conn[data-state="disconnected"]', { timeout: 15000 });
    server = await startServer(port, { drones: DRONES, log: 'server-restarted.log' });
    await page.waitForSelector('#conn[data-state="connected"]', { timeout: 30000 });
    await waitFor('fresh telemetry', async () => (await consoleState(page)).telemetry_frames > framesBefore + 10);
    // The restarted server's drones are on the ground again, and the page shows them.
    await waitFor('idle drones in the table', async () => {
      const st = await page.$$eval('#drone-rows tr[data-id] td.st', (c) => c.map((x) => x.textContent));
      return st.length === DRONES && st.every((s) => s !== 'emergency stop');
    });
  });
});

describe('replay of a recorded flight', () => {
  let rServer;
  let rBrowser;
  let rPage;
  let dir;

  before(async () => {
    // Record a short flight with the real server: take off, climb, hover, stop the server.
    dir = mkdtempSync(join(tmpdir(), 'swarmdeck-e2e-rec-'));
    const recPort = await freePort();
    const rec = await startServer(recPort, { drones: 2, log: 'server-record.log', extra: ['--record', dir] });
    const r = await post(rec.base, '/swarm/commands', { type: 'takeoff', height_m: 0.6 });
    assert.equal(r.status, 200, JSON.stringify(r.body));
    await waitFor('the recorded drones to climb', async () => {
      const list = await api(rec.base, '/drones');
      return list.every((d) => d.position_m[2] > 0.4);
    }, { timeoutMs: 30000 });
    // A few seconds of hover too, so the replay is long enough to pause mid-flight.
    const t0 = (await api(rec.base, '/health')).t_s;
    await waitFor('3 s of recorded hover', async () => (await api(rec.base, '/health')).t_s > t0 + 3, { timeoutMs: 30000 });
    await rec.stop();
    const files = readdirSync(dir).filter((f) => f.endsWith('.mcap'));
    assert.equal(files.length, 1, `recordings: ${files}`);
    const replayPort = await freePort();
    rServer = await startServer(replayPort, { drones: 1, log: 'server-replay.log', extra: ['--replay', join(dir, files[0])] });
    rBrowser = await launch();
    rPage = await rBrowser.newPage({ viewport: { width: 1280, height: 800 } });
    await rPage.goto(`${rServer.base}/?backend=gl`);
    await rPage.waitForSelector('#view[data-ready="true"]', { timeout: 60000 });
  });

  after(async () => {
    if (rPage) await rPage.screenshot({ path: join(ARTEFACTS, '05-replay.png') }).catch(() => {});
    await rBrowser?.close();
    await rServer?.stop();
    if (dir) rmSync(dir, { recursive: true, force: true });
  });

  test('the timeline shows the recording and pauses, plays and seeks it', async () => {
    await rPage.waitForSelector('#replay:not([hidden])', { timeout: 15000 });
    const status = await api(rServer.base, '/replay');
    assert.ok(status.duration_s > 1, `duration ${status.duration_s}`);
    assert.match(await rPage.textContent('#replay-file'), /\.mcap$/);
    // The recorded drones are in the list.
    await waitFor('the recorded drones in the table', async () => (await rPage.locator('#drone-rows tr[data-id]').count()) === 2);
    // Pause (or play, whichever the button offers), and the server follows.
    const toggle = rPage.locator('#replay-toggle');
    const wasPaused = status.paused;
    await toggle.click();
    await waitFor('the server to flip pause', async () => (await api(rServer.base, '/replay')).paused === !wasPaused);
    if (wasPaused) {
      await toggle.click();
      await waitFor('paused again', async () => (await api(rServer.base, '/replay')).paused === true);
    }
    await waitFor('the button to offer Play', async () => (await toggle.textContent()) === 'Play');
    // Seek with the slider while paused: the server jumps there and stays.
    const target = Math.min(1.0, status.duration_s / 2);
    await rPage.locator('#replay-seek').fill(String(target));
    await waitFor(`the replay at ${target} s`, async () => {
      const s = await api(rServer.base, '/replay');
      return Math.abs(s.position_s - target) < 0.15 && s.paused;
    });
    await waitFor('the page to show the position', async () => (await rPage.textContent('#replay-pos')).startsWith(target.toFixed(1)));
  });
});
