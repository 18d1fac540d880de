// `cargo xtask bench-web`: the console's frame time with N synthetic drones (`?bench=N`, no
// drone server), at 10, 100 and 1000 drones in one run, in headless Chromium on the WebGL2
// path (SwiftShader, software rendering); and the gzipped size of the WASM.
//
// Two figures per N, both medians over the app's measured frames:
// - frame_median_ms: the interval between animation frames with the frame-rate cap removed
//   (--disable-frame-rate-limit --disable-gpu-vsync), i.e. the real throughput including
//   the software rasteriser;
// - cpu_median_ms: the time of the app's own frame function (scene build, input, panels,
//   command submission), excluding the synthetic telemetry generation.
import { readFileSync, writeFileSync } from 'node:fs';
import { gzipSync } from 'node:zlib';
import { join } from 'node:path';
import { ARTEFACTS, WEB_DIR, freePort, launch, serveStatic, waitFor } from './lib.mjs';

const counts = (process.env.BENCH_COUNTS ?? '10,100,1000').split(',').map(Number);
// Extra query parameters, e.g. BENCH_QUERY='trails=0&forces=0' to see what the lines cost.
const extra = process.env.BENCH_QUERY ? `&${process.env.BENCH_QUERY}` : '';
const port = await freePort();
const srv = await serveStatic(WEB_DIR, port);
const browser = await launch(['--disable-frame-rate-limit', '--disable-gpu-vsync']);
const results = [];
try {
  for (const n of counts) {
    const page = await browser.newPage({ viewport: { width: 1280, height: 800 } });
    await page.goto(`http://127.0.0.1:${port}/?backend=gl&bench=${n}${extra}`);
    const handle = await page.waitForSelector('#view[data-bench]', { timeout: 120000 });
    const r = JSON.parse(await handle.getAttribute('data-bench'));
    await page.screenshot({ path: join(ARTEFACTS, `bench-${n}.png`) });
    results.push(r);
    console.log(`bench-web: ${String(n).padStart(5)} drones  frame ${r.frame_median_ms.toFixed(2)} ms  cpu ${r.cpu_median_ms.toFixed(2)} ms  (${r.backend}, ${r.frames} frames)`);
    await page.close();
  }
} finally {
  await browser.close();
  srv.close();
}
const wasm = readFileSync(join(WEB_DIR, 'pkg', 'swarmdeck_web_bg.wasm'));
const gz = gzipSync(wasm, { level: 9 }).length;
const by = Object.fromEntries(results.map((r) => [r.drones, r]));
const summary = { results, wasm_bytes: wasm.length, wasm_gzip_bytes: gz };
if (by[10] && by[1000]) {
  summary.frame_ratio_1000_over_10 = by[1000].frame_median_ms / by[10].frame_median_ms;
  summary.cpu_ratio_1000_over_10 = by[1000].cpu_median_ms / by[10].cpu_median_ms;
  console.log(`bench-web: ratio 1000/10  frame ${summary.frame_ratio_1000_over_10.toFixed(2)}x  cpu ${summary.cpu_ratio_1000_over_10.toFixed(2)}x  (ambition <= 1.5x)`);
}
console.log(`bench-web: WASM ${(wasm.length / 1e6).toFixed(2)} MB, gzipped ${(gz / 1e6).toFixed(3)} MB (ambition <= 1.5 MB)`);
writeFileSync(join(ARTEFACTS, 'bench.json'), JSON.stringify(summary, null, 2));
