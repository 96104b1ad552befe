// The site's terrain from 3D Tiles in the web viewer, end to end: a live
// atlasd on a loopback port (port 0) with a small simulated campaign pushed
// over HTTP (tools/push_campaign.sh) and a Mars site anchor (so the tileset's
// root carries a transform to the body-fixed frame), a content budget small
// enough (--tile-max-triangles) that the tree has leaves at several levels,
// and the page in Debian's headless Chromium driven by playwright-core.
// Checks: 3d-tiles-renderer reads tileset.json and draws the terrain with no
// console errors, page errors or failed requests; tiles of several levels
// are requested and loaded; the view is not blank; the terrain lands on the
// submaps' extent; from far away screen-space error asks for fewer and
// coarser contents; selecting a submap shows it instead, and
// clearing the selection brings the terrain back. A screenshot goes to --out.
//
//   node tiles_test.mjs --atlas BIN --atlasd BIN --web-root DIR --node-modules DIR
//                       --push tools/push_campaign.sh --out DIR
import { mkdirSync, mkdtempSync, readdirSync, rmSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';

import { Atlasd, check, collectProblems, finish, launchBrowser, loadChromium, parseArgs, run } from './harness.mjs';

const args = parseArgs('tiles_test.mjs', ['atlas', 'atlasd', 'web-root', 'node-modules', 'push', 'out']);
const SCANS = 6;
const BUDGET = 1500; // triangles a content: leaves at several levels from a few scans
const chromium = loadChromium('tiles_test.mjs', args['node-modules']);

const work = mkdtempSync(join(tmpdir(), 'ta-tiles-'));
mkdirSync(args.out, { recursive: true });
const atlasd = new Atlasd(args.atlasd, args['web-root']);
let browser = null;

const levelOf = (path) => Number(path.split('/')[0]);

async function main() {
  const scans = join(work, 'scans');
  run(args.atlas, ['simulate', '--campaign', String(SCANS), '--points', '6000', '--threads', '1', '--out', scans]);
  if (readdirSync(scans).filter((f) => /^scan_\d+\.ply$/.test(f)).length !== SCANS) throw new Error('simulate wrote too few scans');
  const db = join(work, 'atlas.db');
  const admin = run(args.atlas, ['token', 'create', '--db', db, '--role', 'admin', '--name', 'tiles-admin']).trim();
  // Levels of detail, so the inner tiles have content (a new atlas makes none).
  run(args.atlas, ['levels', 'set', '--db', db, '--max-errors-m', '0.05,0.2,1']);
  let log = '';
  const port = await atlasd.start(db, ['--allow-anonymous-reads', '--tile-max-triangles', String(BUDGET)], (d) => {
    log += d;
  });
  const url = `http://127.0.0.1:${port}`;
  const site = await fetch(`${url}/v1/site`, {
    method: 'PUT',
    headers: { Authorization: `Bearer ${admin}`, 'Content-Type': 'application/json' },
    body: JSON.stringify({ name: 'jezero', body: 'Mars', latitude_deg: 18.4447, longitude_deg: 77.4508, height_m: -2569 }),
  });
  if (site.status !== 200) throw new Error(`PUT /v1/site: ${site.status} ${await site.text()}`);
  run('bash', [args.push, scans, url, admin], { env: { ...process.env, ATLAS: args.atlas } });

  // What the page will read, straight from the server: leaves at several levels.
  const tileset = await (await fetch(`${url}/v1/tiles/tileset.json`)).json();
  const leafLevels = new Set();
  const inner = new Set(); // inner tiles' contents: the stored levels of detail
  let contents = 0;
  const walk = (tile) => {
    if (tile.content) {
      ++contents;
      if (tile.children) inner.add(tile.content.uri);
      else leafLevels.add(levelOf(tile.content.uri));
    }
    for (const c of tile.children || []) walk(c);
  };
  walk(tileset.root);
  check(`the tileset has leaves at several levels (${[...leafLevels].sort().join(', ')}; ${contents} contents)`,
    leafLevels.size >= 2, JSON.stringify([...leafLevels]));
  check(`inner tiles show levels of detail (${inner.size} contents)`, inner.size > 0);
  check('the tileset root carries the transform to the body-fixed frame', Array.isArray(tileset.root.transform) &&
    tileset.root.transform.length === 16);

  browser = await launchBrowser(chromium);
  const page = await (await browser.newContext({ viewport: { width: 1400, height: 860 } })).newPage();
  const problems = collectProblems(page, []);
  const fetched = new Set();
  page.on('response', (r) => {
    const path = new URL(r.url()).pathname;
    if (r.status() === 200 && /^\/v1\/tiles\/\d+\//.test(path)) fetched.add(path.replace('/v1/tiles/', ''));
  });

  await page.goto(`${url}/`);
  await page.waitForSelector('body[data-ready="true"]', { timeout: 60000 });
  await page.waitForSelector('body[data-terrain="shown"]', { timeout: 60000 });
  // Loading settles: every content asked for is drawn.
  const settle = (atLeast = 1) =>
    page.waitForFunction(
      (n) => {
        const t = window.atlasViewer.terrain;
        return t.tiles && t.loaded >= n && t.tiles.stats.downloading === 0 && t.tiles.stats.parsing === 0 &&
          t.tiles.stats.queued === 0 && t.loaded >= t.requested.size;
      },
      atLeast,
      { timeout: 120000, polling: 500 },
    );
  await settle();
  const first = await page.evaluate(() => ({
    requested: [...window.atlasViewer.terrain.requested],
    loaded: window.atlasViewer.terrain.loaded,
    errors: window.atlasViewer.terrain.errors,
    drawn: window.atlasViewer.view.drawnFraction(),
  }));
  await page.screenshot({ path: join(args.out, 'terrain.png') });
  const levels = new Set(first.requested.map(levelOf));
  check(`3d-tiles-renderer asks for tiles of several levels (${[...levels].sort().join(', ')})`, levels.size >= 2,
    JSON.stringify(first.requested));
  check(`the contents asked for load and are drawn (${first.loaded} of ${first.requested.length})`,
    first.loaded >= first.requested.length && first.errors.length === 0, JSON.stringify(first.errors));
  check('the server answered every content the page asked for', first.requested.every((p) => fetched.has(p)));
  check(`the terrain is drawn, not blank (${(100 * first.drawn).toFixed(1)} % of the view)`, first.drawn > 0.01);

  // Where the terrain is: the drawn contents' box in the scene (W in y-up:
  // x, z up, -y) is the atlas's extent, so the root transform and the
  // viewer's inverse of it cancel.
  const placed = await page.evaluate(async () => {
    const { terrain } = window.atlasViewer;
    let box = null;
    terrain.tiles.group.updateMatrixWorld(true);
    terrain.tiles.group.traverse((node) => {
      if (!node.isMesh || !node.visible) return;
      node.geometry.computeBoundingBox();
      const b = node.geometry.boundingBox.clone().applyMatrix4(node.matrixWorld);
      box = box ? box.union(b) : b;
    });
    const extent = (await (await fetch('/v1/atlas')).json()).extent;
    let visibleError = 0;
    for (const t of terrain.tiles.visibleTiles) visibleError = Math.max(visibleError, t.geometricError || 0);
    return { min: box.min.toArray(), max: box.max.toArray(), extent, visibleError };
  });
  const e = placed.extent;
  const want = { min: [e.min[0], e.min[2], -e.max[1]], max: [e.max[0], e.max[2], -e.min[1]] };
  const off = Math.max(...[0, 1, 2].flatMap((i) => [Math.abs(placed.min[i] - want.min[i]), Math.abs(placed.max[i] - want.max[i])]));
  // A level of detail leaves out points up to its error: the extent of what
  // is drawn is within the visible contents' largest geometricError of it.
  const tolerance = Math.max(0.02, 0.005 + placed.visibleError);
  check(`the terrain lands on the submaps' extent in W (within ${(off * 1000).toFixed(1)} mm, ` +
    `${(tolerance * 1000).toFixed(1)} allowed)`, off < tolerance,
    JSON.stringify({ placed, want }));

  // Far away, screen-space error stops the refinement higher up the tree:
  // fewer contents, none of the finest levels.
  await page.evaluate(async () => {
    const { view, terrain } = window.atlasViewer;
    const target = view.controls.target.clone();
    const dir = view.camera.position.clone().sub(target).normalize();
    view.camera.position.copy(target).addScaledVector(dir, 3000);
    view.camera.far = 100000;
    view.camera.updateProjectionMatrix();
    view.controls.update();
    await terrain.start();
    view.render();
  });
  await page.waitForTimeout(1500);
  await settle(0);
  const far = await page.evaluate(() => [...window.atlasViewer.terrain.requested]);
  const farLevels = new Set(far.map(levelOf));
  check(`from 3 km the view asks for fewer contents (${far.length} of ${first.requested.length}), of coarser levels` +
    ` (${[...farLevels].sort().join(', ') || 'none'})`,
    far.length < first.requested.length && Math.max(...farLevels, -1) < Math.max(...levels));
  check('from 3 km the view draws inner tiles (levels of detail)', far.some((p) => inner.has(p)), JSON.stringify(far));

  // A submap selected shows its mesh instead; clearing the selection brings the terrain back.
  await page.evaluate(() => window.atlasViewer.select([window.atlasViewer.state.submaps[0].id]));
  await page.waitForFunction(() => document.body.dataset.meshState === 'shown', null, { timeout: 60000 });
  check('selecting a submap hides the terrain', await page.evaluate(() => document.body.dataset.terrain === 'off' &&
    !window.atlasViewer.terrain.tiles.group.visible));
  await page.evaluate(() => window.atlasViewer.select([]));
  await page.waitForSelector('body[data-terrain="shown"]', { timeout: 60000 });
  check('clearing the selection shows the terrain again', await page.evaluate(() => window.atlasViewer.terrain.tiles.group.visible));
  check('no console errors, page errors or failed requests', problems.length === 0, problems.join('; '));
  writeFileSync(join(args.out, 'atlasd.log'), log);
}

await finish(main, async () => {
  if (browser) await browser.close().catch(() => {});
  await atlasd.stop();
  rmSync(work, { recursive: true, force: true });
});
