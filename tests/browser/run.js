#!/usr/bin/env node
// Browser test of a run's viewer outputs in headless Chromium (Debian's /usr/bin/chromium driven
// by puppeteer-core; no browser download). Serves the run folder and this folder on 127.0.0.1
// only, then checks
//   report.html: no console error, every picture loaded, one card per building of report.json;
//   tiles/tileset.json (tiles.html, 3d-tiles-renderer + three): no console error, every tile's
//     content requested and decoded, and every vertex of each building tile within 1 m of where
//     the georeference puts that building's model.obj vertex (proj4 for UTM, independent of
//     GeographicLib), the building's centre within 1 m in latitude/longitude.
// usage: node run.js <run output folder> [--screenshots <dir>]
//        node run.js <run output folder> --serve [port]   (no checks: serves the pages to look at)
// Exit code 0 when every check passes, 1 otherwise.
'use strict';
const fs = require('fs');
const http = require('http');
const path = require('path');
const puppeteer = require('puppeteer-core');
const proj4 = require('proj4');

const args = process.argv.slice(2);
const runDir = path.resolve(args[0] || '');
const shotIdx = args.indexOf('--screenshots');
const shotDir = shotIdx >= 0 ? path.resolve(args[shotIdx + 1]) : null;
const chromium = process.env.OWT_CHROMIUM || '/usr/bin/chromium';
if (!args[0] || !fs.existsSync(path.join(runDir, 'report.json'))) {
  console.error('usage: node run.js <run output folder with report.json> [--screenshots <dir>]');
  process.exit(2);
}

let passed = 0, failed = 0;
function check(ok, what) {
  if (ok) passed++; else failed++;
  console.log(`${ok ? 'PASS' : 'FAIL'} ${what}`);
}

// --- a static server for /run/ (the run folder), /app/ (this folder), /node_modules/ ---
const types = { '.html': 'text/html', '.js': 'text/javascript', '.mjs': 'text/javascript', '.json': 'application/json',
  '.glb': 'model/gltf-binary', '.png': 'image/png', '.jpg': 'image/jpeg', '.wasm': 'application/wasm' };
const roots = { '/run/': runDir, '/app/': __dirname, '/node_modules/': path.join(__dirname, 'node_modules') };
const server = http.createServer((req, res) => {
  const u = decodeURIComponent(new URL(req.url, 'http://127.0.0.1').pathname);
  for (const [prefix, root] of Object.entries(roots)) {
    if (!u.startsWith(prefix)) continue;
    const file = path.resolve(root, u.slice(prefix.length));
    if (!file.startsWith(path.resolve(root) + path.sep)) break;
    fs.readFile(file, (err, data) => {
      if (err) { res.writeHead(404); res.end(); return; }
      res.writeHead(200, { 'Content-Type': types[path.extname(file)] || 'application/octet-stream' });
      res.end(data);
    });
    return;
  }
  res.writeHead(404);
  res.end();
});

// --- geodesy (WGS84) ---
const A = 6378137.0, F = 1 / 298.257223563, E2 = F * (2 - F);
function toEcef(latDeg, lonDeg, h) {
  const lat = latDeg * Math.PI / 180, lon = lonDeg * Math.PI / 180;
  const n = A / Math.sqrt(1 - E2 * Math.sin(lat) ** 2);
  return [(n + h) * Math.cos(lat) * Math.cos(lon), (n + h) * Math.cos(lat) * Math.sin(lon), (n * (1 - E2) + h) * Math.sin(lat)];
}
function toGeodetic([x, y, z]) {
  const p = Math.hypot(x, y), lon = Math.atan2(y, x);
  let lat = Math.atan2(z, p * (1 - E2)), h = 0;
  for (let i = 0; i < 10; i++) {
    const n = A / Math.sqrt(1 - E2 * Math.sin(lat) ** 2);
    h = p / Math.cos(lat) - n;
    lat = Math.atan2(z, p * (1 - E2 * n / (n + h)));
  }
  return [lat * 180 / Math.PI, lon * 180 / Math.PI, h];
}
// Local production point -> ECEF, from report.json's georeference.
function localToEcefFn(georef) {
  const srs = georef.srs, o = georef.srs_origin;
  let m;
  if ((m = /^EPSG:32([67])(\d\d)$/.exec(srs))) {
    const utm = `+proj=utm +zone=${Number(m[2])}${m[1] === '7' ? ' +south' : ''} +datum=WGS84 +units=m +no_defs`;
    return ([x, y, z]) => {
      const [lon, lat] = proj4(utm, 'WGS84', [o[0] + x, o[1] + y]);
      return toEcef(lat, lon, o[2] + z);
    };
  }
  if ((m = /^ENU:([-0-9.eE+]+),([-0-9.eE+]+)$/.exec(srs))) {
    const lat0 = Number(m[1]) * Math.PI / 180, lon0 = Number(m[2]) * Math.PI / 180;
    const e0 = toEcef(Number(m[1]), Number(m[2]), 0);
    const E = [-Math.sin(lon0), Math.cos(lon0), 0];
    const N = [-Math.sin(lat0) * Math.cos(lon0), -Math.sin(lat0) * Math.sin(lon0), Math.cos(lat0)];
    const U = [Math.cos(lat0) * Math.cos(lon0), Math.cos(lat0) * Math.sin(lon0), Math.sin(lat0)];
    return ([x, y, z]) => [0, 1, 2].map((k) => e0[k] + E[k] * (o[0] + x) + N[k] * (o[1] + y) + U[k] * (o[2] + z));
  }
  throw new Error(`unsupported SRS ${srs}`);
}
function objVertices(file) {
  return fs.readFileSync(file, 'utf8').split('\n').filter((l) => l.startsWith('v ')).map((l) => l.trim().split(/\s+/).slice(1, 4).map(Number));
}
function dist(a, b) { return Math.hypot(a[0] - b[0], a[1] - b[1], a[2] - b[2]); }
function llCentre(points) {
  const ll = points.map(toGeodetic);
  const lat = ll.map((p) => p[0]), lon = ll.map((p) => p[1]);
  return [(Math.min(...lat) + Math.max(...lat)) / 2, (Math.min(...lon) + Math.max(...lon)) / 2];
}

function watch(page, label, errors) {
  page.on('console', (m) => { if (m.type() === 'error') errors.push(`${label} console: ${m.text()}`); });
  page.on('pageerror', (e) => errors.push(`${label} page error: ${e.message}`));
  page.on('requestfailed', (r) => errors.push(`${label} request failed: ${r.url()}`));
  page.on('response', (r) => { if (r.status() >= 400) errors.push(`${label} HTTP ${r.status()}: ${r.url()}`); });
}

async function serve() {
  const i = args.indexOf('--serve');
  const port = Number(args[i + 1]) || 8080;
  await new Promise((r) => server.listen(port, '127.0.0.1', r));
  const base = `http://127.0.0.1:${port}`;
  console.log(`QA page:  ${base}/run/report.html`);
  console.log(`tileset:  ${base}/app/tiles.html?tileset=/run/tiles/tileset.json&interactive=1`);
  console.log(`(any 3D Tiles viewer can load ${base}/run/tiles/tileset.json; Ctrl-C to stop)`);
}

async function main() {
  if (args.includes('--serve')) return serve();
  if (!fs.existsSync(chromium)) {
    console.log(`SKIP: ${chromium} not found (apt-get install chromium)`);
    process.exit(0);
  }
  await new Promise((r) => server.listen(0, '127.0.0.1', r));
  const base = `http://127.0.0.1:${server.address().port}`;
  const browser = await puppeteer.launch({
    executablePath: chromium,
    headless: true,
    args: ['--no-sandbox', '--disable-dev-shm-usage', '--use-angle=swiftshader', '--enable-unsafe-swiftshader',
      '--disable-background-networking', '--no-first-run'],
  });
  const report = JSON.parse(fs.readFileSync(path.join(runDir, 'report.json'), 'utf8'));
  const buildings = report.buildings || [];
  try {
    // --- report.html ---
    if (fs.existsSync(path.join(runDir, 'report.html'))) {
      const errors = [];
      const page = await browser.newPage();
      watch(page, 'report.html', errors);
      await page.setViewport({ width: 1100, height: 1200 });
      await page.goto(`${base}/run/report.html`, { waitUntil: 'load', timeout: 30000 });
      const info = await page.evaluate(() => ({
        images: [...document.images].map((i) => ({ ok: i.complete && i.naturalWidth > 0, alt: i.alt })),
        cards: [...document.querySelectorAll('.card.building')].map((c) => Number(c.dataset.id)),
        stages: document.querySelectorAll('#stages tr').length - 1,
      }));
      const withModel = buildings.filter((b) => b.status !== 'failed').length;
      check(errors.length === 0, `report.html: no console error${errors.length ? ' (' + errors.join('; ') + ')' : ''}`);
      check(info.images.length >= 2 * withModel && info.images.length > 0 === withModel > 0,
        `report.html: ${info.images.length} pictures for ${withModel} buildings with a model`);
      check(info.images.every((i) => i.ok), `report.html: every picture loaded (${info.images.filter((i) => !i.ok).map((i) => i.alt).join(', ') || 'all'})`);
      check(info.cards.length === buildings.length && buildings.every((b) => info.cards.includes(b.id)),
        `report.html: one card per building (${info.cards.length} of ${buildings.length})`);
      // The page is written before its own stage ("html") is timed.
      const stages = (report.stages || []).filter((s) => s.name !== 'html').length;
      check(info.stages === stages, `report.html: ${info.stages} stage rows for ${stages} stages`);
      if (shotDir) await page.screenshot({ path: path.join(shotDir, 'report_html.png'), fullPage: true });
      await page.close();
    } else {
      console.log('report.html: not written by this run, not checked');
    }

    // --- tiles/tileset.json ---
    const tsFile = path.join(runDir, 'tiles', 'tileset.json');
    if (fs.existsSync(tsFile)) {
      const tileset = JSON.parse(fs.readFileSync(tsFile, 'utf8'));
      const uris = [];
      (function walk(t) { if (t.content) uris.push(t.content.uri); (t.children || []).forEach(walk); })(tileset.root);
      const errors = [];
      const page = await browser.newPage();
      watch(page, 'tiles.html', errors);
      await page.setViewport({ width: 800, height: 600 });
      await page.goto(`${base}/app/tiles.html?tileset=/run/tiles/tileset.json`, { waitUntil: 'load', timeout: 30000 });
      await page.waitForFunction(() => window.owtResult && window.owtResult.done, { timeout: 50000, polling: 200 });
      const res = await page.evaluate(() => window.owtResult);
      if (process.env.OWT_BROWSER_DEBUG) console.log(JSON.stringify(res.phases), JSON.stringify(res.stats));
      if (shotDir) await page.screenshot({ path: path.join(shotDir, 'tileset.png') });
      await page.close();
      check(errors.length === 0 && !res.error && res.failed.length === 0,
        `tileset: no console error${errors.length || res.error || res.failed.length ? ' (' + [...errors, res.error, ...res.failed].filter(Boolean).join('; ') + ')' : ''}`);
      const loaded = new Set(res.loaded.map((l) => l.uri));
      for (const u of uris) check(loaded.has(u), `tileset: ${u} requested and decoded`);
      const coarse = tileset.root.children.find((c) => c.refine === 'REPLACE');
      if (coarse) check(res.phases[0].loaded.includes(coarse.content.uri), `tileset: the coarse patch ${coarse.content.uri} is shown from ${res.phases[0].distance} m`);
      const toEcef = localToEcefFn(report.georeference);
      for (const l of res.loaded) {
        const m = /buildings\/(\d+)(\/model)?\.glb$/.exec(l.uri);
        if (!m) continue;
        const obj = path.join(runDir, 'buildings', m[1], 'model.obj');
        if (!fs.existsSync(obj)) { console.log(`tileset: ${obj} missing, building ${m[1]} not located`); continue; }
        const expected = objVertices(obj).map(toEcef);
        let worst = 0;
        for (const p of l.positions) worst = Math.max(worst, Math.min(...expected.map((e) => dist(p, e))));
        check(l.positions.length > 0 && worst < 1.0, `tileset: building ${m[1]}: every vertex within 1 m of its true ECEF place (worst ${worst.toExponential(2)} m)`);
        const [la, lo] = llCentre(l.positions), [eLa, eLo] = llCentre(expected);
        const dN = (la - eLa) * Math.PI / 180 * A, dE = (lo - eLo) * Math.PI / 180 * A * Math.cos(eLa * Math.PI / 180);
        check(Math.hypot(dN, dE) < 1.0, `tileset: building ${m[1]} centre at ${la.toFixed(7)}, ${lo.toFixed(7)} (true ${eLa.toFixed(7)}, ${eLo.toFixed(7)}; ${Math.hypot(dN, dE).toExponential(2)} m apart)`);
      }
    } else {
      console.log('tiles/tileset.json: not written by this run, not checked');
    }
  } finally {
    await browser.close();
    server.close();
  }
  console.log(`browser: ${passed} passed, ${failed} failed`);
  process.exit(failed ? 1 : 0);
}

main().catch((e) => { console.error(e); process.exit(1); });
