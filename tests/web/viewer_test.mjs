// The web viewer end to end: a live atlasd on a loopback port (port 0) with
// a small simulated campaign pushed over HTTP (tools/push_campaign.sh, with an
// admin token: it pushes for any rover and may read the queue), and the page
// in Debian's headless Chromium driven by playwright-core. Checks what an
// operator would: the page loads with no console errors, the footprints
// appear, clicking one renders its mesh in the WebGL view (read back: not
// blank) with its statistics and slope histogram, a box selects several,
// the search narrows the map, scans pushed while the page is open appear
// without a reload (and the summary poll never overlaps itself), the legend
// and the chips use class_colours.json's colours, the mesh cache frees the
// meshes it evicts, the login field works against an atlas that needs a
// token, and with anonymous reads (make run on loopback) none is needed. The
// static routes are probed for path traversal over raw HTTP.
// Screenshots go to --out.
//
//   node viewer_test.mjs --atlas BIN --atlasd BIN --web-root DIR --node-modules DIR
//                        --push tools/push_campaign.sh --out DIR
import { mkdirSync, mkdtempSync, readFileSync, readdirSync, rmSync, symlinkSync, writeFileSync } from 'node:fs';
import { request } from 'node:http';
import { tmpdir } from 'node:os';
import { dirname, join } from 'node:path';
import { fileURLToPath } from 'node:url';

import { Atlasd, check, collectProblems, finish, launchBrowser, loadChromium, parseArgs, run } from './harness.mjs';

const args = parseArgs('viewer_test.mjs', ['atlas', 'atlasd', 'web-root', 'node-modules', 'push', 'out']);
const CLASS_COLOURS = JSON.parse(
  readFileSync(join(dirname(fileURLToPath(import.meta.url)), '..', '..', 'web', 'src', 'class_colours.json'), 'utf8'),
);
const FIRST = 8; // scans pushed before the page opens
const LATER = 4; // pushed while it is open
const chromium = loadChromium('viewer_test.mjs', args['node-modules']);

// GET over raw HTTP, the path sent exactly as given (no URL normalization).
function rawGet(port, path, headers = {}) {
  return new Promise((resolve, reject) => {
    const req = request({ host: '127.0.0.1', port, path, method: 'GET', headers }, (res) => {
      const chunks = [];
      res.on('data', (c) => chunks.push(c));
      res.on('end', () => resolve({ status: res.statusCode, headers: res.headers, body: Buffer.concat(chunks) }));
    });
    req.on('error', reject);
    req.end();
  });
}

async function waitFor(what, fn, timeoutMs = 60000) {
  const deadline = Date.now() + timeoutMs;
  while (Date.now() < deadline) {
    const v = await fn();
    if (v) return v;
    await new Promise((r) => setTimeout(r, 200));
  }
  throw new Error(`timed out waiting for ${what}`);
}

const work = mkdtempSync(join(tmpdir(), 'ta-viewer-'));
mkdirSync(args.out, { recursive: true });
const atlasd = new Atlasd(args.atlasd, args['web-root']);
let browser = null;

async function main() {
  // ---- a simulated campaign, tokens, a live atlasd -------------------------
  const scans = join(work, 'scans');
  run(args.atlas, ['simulate', '--campaign', String(FIRST + LATER), '--points', '4000', '--threads', '1', '--dem',
    '--out', scans]);
  const plys = readdirSync(scans).filter((f) => /^scan_\d+\.ply$/.test(f)).sort();
  if (plys.length !== FIRST + LATER) throw new Error(`simulate wrote ${plys.length} scans`);
  // Two folders of the same campaign: pushed before and after the page opens.
  for (const [dir, part] of [['first', plys.slice(0, FIRST)], ['later', plys.slice(FIRST)]]) {
    mkdirSync(join(work, dir));
    for (const ply of part) {
      symlinkSync(join(scans, ply), join(work, dir, ply));
      const json = ply.replace(/\.ply$/, '.json');
      symlinkSync(join(scans, json), join(work, dir, json));
    }
  }
  const db = join(work, 'atlas.db');
  const token = (role, name) => run(args.atlas, ['token', 'create', '--db', db, '--role', role, '--name', name]).trim();
  const admin = token('admin', 'e2e-admin');
  const operator = token('operator', 'e2e-operator');

  // No --allow-anonymous-reads: the page must send the operator's token.
  let log = '';
  let port = await atlasd.start(db, [], (d) => {
    log += d;
  });
  let url = `http://127.0.0.1:${port}`;

  const dem = await fetch(`${url}/v1/dem?source=simulator`, {
    method: 'PUT',
    headers: { Authorization: `Bearer ${admin}`, 'Content-Type': 'text/plain' },
    body: readFileSync(join(scans, 'dem.asc')),
  });
  if (dem.status !== 200) throw new Error(`PUT /v1/dem: ${dem.status} ${await dem.text()}`);
  // An admin pushes (for any rover) and may read the queue that push_campaign.sh waits on,
  // with the atlas under test (its `atlas push`).
  const pushEnv = { env: { ...process.env, ATLAS: args.atlas } };
  run('bash', [args.push, join(work, 'first'), url, admin], pushEnv);
  // A second rover profile, which the page's picker must offer.
  const careful = { max_slope_deg: 15, max_step_m: 0.15, max_roughness_m: 0.1, radius_m: 0.6, height_m: 1.2 };
  const putCareful = await fetch(`${url}/v1/profiles/careful`, {
    method: 'PUT',
    headers: { Authorization: `Bearer ${admin}`, 'Content-Type': 'application/json' },
    body: JSON.stringify(careful),
  });
  if (putCareful.status !== 200) throw new Error(`PUT /v1/profiles/careful: ${putCareful.status}`);

  // ---- the static routes over raw HTTP --------------------------------------
  const index = await rawGet(port, '/');
  check('GET / is the viewer page as text/html', index.status === 200 && /^text\/html/.test(index.headers['content-type']) &&
    index.body.toString().includes('terrain-atlas'));
  check('GET / revalidates with its ETag (304)',
    (await rawGet(port, '/', { 'If-None-Match': index.headers.etag })).status === 304);
  const js = await rawGet(port, '/assets/viewer.js');
  check('the bundle is text/javascript', js.status === 200 && /^text\/javascript/.test(js.headers['content-type']));
  const wasm = await rawGet(port, '/assets/draco_decoder.wasm');
  check('the Draco decoder is application/wasm', wasm.status === 200 && wasm.headers['content-type'] === 'application/wasm' &&
    wasm.body.subarray(0, 4).toString('latin1') === '\0asm');
  for (const path of ['/assets/../index.html', '/assets/%2e%2e/index.html', '/assets/%2e%2e%2findex.html',
    '/assets/..%2f..%2fCMakeCache.txt', '/../CMakeCache.txt', '/assets//etc/passwd', '/assets/%2fetc%2fpasswd',
    '/assets/missing.js', '/index.html']) {
    const r = await rawGet(port, path);
    check(`${path} answers 404, not a file`, r.status === 404 && /problem\+json/.test(r.headers['content-type']),
      `status ${r.status}`);
  }

  // ---- the page, signed in --------------------------------------------------
  browser = await launchBrowser(chromium);
  const context = await browser.newContext({ viewport: { width: 1400, height: 860 } });
  await context.addInitScript((t) => sessionStorage.setItem('terrain-atlas.token', t), operator);
  const page = await context.newPage();
  const problems = collectProblems(page, []);
  // The summary the page polls: never two requests for it at once.
  const summaryPolls = { inFlight: 0, most: 0, total: 0 };
  const isSummary = (r) => new URL(r.url()).pathname === '/v1/atlas';
  page.on('request', (r) => {
    if (!isSummary(r)) return;
    ++summaryPolls.total;
    summaryPolls.most = Math.max(summaryPolls.most, ++summaryPolls.inFlight);
  });
  for (const event of ['requestfinished', 'requestfailed']) {
    page.on(event, (r) => {
      if (isSummary(r)) --summaryPolls.inFlight;
    });
  }

  await page.goto(`${url}/`);
  await page.waitForSelector('body[data-ready="true"]', { timeout: 60000 });
  const shown = Number(await page.getAttribute('body', 'data-footprints'));
  check(`the ${FIRST} footprints appear on the map`, shown === FIRST, `saw ${shown}`);
  const mapDrawn = await page.evaluate(() => {
    const c = document.getElementById('map');
    const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
    const colours = new Set();
    for (let i = 0; i < d.length; i += 4 * 97) colours.add((d[i] >> 4) * 256 + (d[i + 1] >> 4) * 16 + (d[i + 2] >> 4));
    return colours.size;
  });
  check('the map is drawn (hillshade and footprints)', mapDrawn > 20, `${mapDrawn} colours`);
  // One home for the class colours: the legend's swatches are class_colours.json's.
  const swatches = await page.evaluate(() =>
    Object.fromEntries(
      [...document.querySelectorAll('.legend .sw')].map((e) => [e.classList[1], getComputedStyle(e).backgroundColor]),
    ),
  );
  const rgb = (hex) => `rgb(${[1, 3, 5].map((i) => parseInt(hex.slice(i, i + 2), 16)).join(', ')})`;
  const expectedSwatches = Object.fromEntries(Object.entries(CLASS_COLOURS).map(([k, v]) => [k, rgb(v)]));
  check('the legend shows the classes in class_colours.json\'s colours',
    JSON.stringify(swatches, Object.keys(expectedSwatches).sort()) ===
      JSON.stringify(expectedSwatches, Object.keys(expectedSwatches).sort()),
    JSON.stringify(swatches));

  // The submaps are classified at ingest, so the per-cell class map is there:
  // its toggle shows, and turning it on draws the cells the API answered.
  const extent = await page.evaluate(() => window.atlasViewer.map.extent());
  const bbox = [extent.x0, extent.y0, extent.x1, extent.y1].map((v) => v.toFixed(3)).join(',');
  const cellsAnswer = await (await fetch(`${url}/v1/classification?bbox=${bbox}`, {
    headers: { authorization: `Bearer ${operator}` },
  })).json();
  const observed = cellsAnswer.cells ? cellsAnswer.cells.observed_cells : 0;
  await page.waitForSelector('#l-cells-label:not([hidden])', { timeout: 20000 }).catch(() => {});
  const toggleShown = await page.isVisible('#l-cells-label');
  if (toggleShown) await page.check('#l-cells');
  const drawnCells = await page.evaluate(() => (window.atlasViewer.map.cells || []).length);
  check(`the class-map layer shows the API's observed cells (${observed})`,
    observed > 0 && toggleShown && drawnCells === observed && (await page.isChecked('#l-cells')),
    `toggle ${toggleShown}, ${drawnCells} drawn`);

  // The cost-map layer, and a route planned by two clicks: two free cells the
  // API routes between (found over HTTP first), clicked on the map; both for
  // the profile picked, 'careful'.
  await page.check('#l-cost');
  await page.waitForFunction(() => Boolean(window.atlasViewer.map.costmap), null, { timeout: 60000 }).catch(() => {});
  const costCells = await page.evaluate(() => {
    const m = window.atlasViewer.map.costmap;
    return m ? m.canvas.width * m.canvas.height : 0;
  });
  check('the cost-map layer draws the cost map', costCells > 0, `${costCells} cells`);
  const picked = await page.evaluate(() => ({
    options: [...document.getElementById('profile').options].map((o) => o.value),
    drawn: window.atlasViewer.map.costmap?.profile,
  }));
  check('the profile picker offers the atlas\'s profiles, the default drawn first',
    picked.options.join(',') === 'default,careful' && picked.drawn === 'default',
    JSON.stringify(picked));
  await page.selectOption('#profile', 'careful');
  await page.waitForFunction(() => window.atlasViewer.map.costmap?.profile === 'careful', null, { timeout: 60000 })
    .catch(() => {});
  check('picking a profile draws its cost map',
    (await page.evaluate(() => window.atlasViewer.map.costmap?.profile)) === 'careful');
  const auth = { headers: { authorization: `Bearer ${operator}` } };
  const costAnswer = await (await fetch(`${url}/v1/costmap?bbox=${bbox}&cell_m=0.5&profile=careful`, auth)).json();
  const free = [];
  for (let r = 0; r < costAnswer.rows; r += 2) {
    for (let c = 0; c < costAnswer.cols; c += 2) {
      const v = costAnswer.cost[r * costAnswer.cols + c];
      if (v !== null && v < 0.3) free.push([costAnswer.x0_m + (c + 0.5) * 0.5, costAnswer.y0_m + (r + 0.5) * 0.5]);
    }
  }
  let ends = null;
  for (let k = 0; k < 40 && !ends && free.length > 1; ++k) {
    const a = free[(k * 7919) % free.length];
    const b = free[(k * 104729 + free.length / 2) % free.length | 0];
    if (Math.hypot(a[0] - b[0], a[1] - b[1]) < 3) continue;
    const r = await fetch(`${url}/v1/route?from=${a.join(',')}&to=${b.join(',')}&profile=careful`, auth);
    if (r.status === 200) ends = [a, b];
  }
  check('the API finds a route between two free cells', Boolean(ends), `${free.length} free cells`);
  if (ends) {
    await page.click('#route-mode');
    const mapBoxRoute = await page.locator('#map').boundingBox();
    for (const [x, y] of ends) {
      const [sx, sy] = await page.evaluate(([px, py]) => window.atlasViewer.map.toScreen(px, py), [x, y]);
      await page.mouse.click(mapBoxRoute.x + sx, mapBoxRoute.y + sy);
    }
    await page.waitForFunction(() => (window.atlasViewer.map.route?.points || []).length >= 2, null, { timeout: 60000 }).catch(() => {});
    const planned = await page.evaluate(() => ({
      points: (window.atlasViewer.map.route?.points || []).length,
      profile: window.atlasViewer.map.route?.profile,
      text: document.getElementById('route-info').textContent,
    }));
    check('two clicks in route mode draw the route with its properties, for the picked profile',
      planned.points >= 2 && / m · slope/.test(planned.text) && planned.profile === 'careful' &&
        / · profile careful$/.test(planned.text),
      `${planned.points} points, "${planned.text}"`);
    await page.screenshot({ path: join(args.out, 'viewer-route.png') });
    await page.click('#route-mode');
  }
  // The picked profile deleted: the picker falls back on the default when next opened.
  const deleted = await fetch(`${url}/v1/profiles/careful`, {
    method: 'DELETE',
    headers: { Authorization: `Bearer ${admin}` },
  });
  check('an admin deletes a profile (204)', deleted.status === 204, `status ${deleted.status}`);
  await page.focus('#profile');
  await page.waitForFunction(() => window.atlasViewer.map.costmap?.profile === 'default', null, { timeout: 60000 })
    .catch(() => {});
  const after = await page.evaluate(() => ({
    options: [...document.getElementById('profile').options].map((o) => o.value),
    value: document.getElementById('profile').value,
    drawn: window.atlasViewer.map.costmap?.profile,
  }));
  check('a deleted profile leaves the picker, which falls back on the default',
    after.options.join(',') === 'default' && after.value === 'default' && after.drawn === 'default',
    JSON.stringify(after));
  await page.uncheck('#l-cost');

  // Click the footprint of the first submap, at its centre (nearest its pose).
  const target = await page.evaluate(() => {
    const { map, state } = window.atlasViewer;
    const s = state.submaps[0];
    const [x, y] = map.toScreen((s.box.min[0] + s.box.max[0]) / 2, (s.box.min[1] + s.box.max[1]) / 2);
    return { x, y };
  });
  const mapBox = await page.locator('#map').boundingBox();
  await page.mouse.click(mapBox.x + target.x, mapBox.y + target.y);
  await page.waitForSelector('body[data-mesh-state="shown"]', { timeout: 60000 });
  const one = await page.evaluate(() => ({
    selected: window.atlasViewer.state.selected.length,
    drawn: window.atlasViewer.view.drawnFraction(),
    bars: [...document.querySelectorAll('#histogram rect.bar')].filter((r) => Number(r.getAttribute('height')) > 0).length,
    rows: document.querySelectorAll('#stats tr').length,
  }));
  check('clicking a footprint selects one submap', one.selected === 1, `${one.selected}`);
  check('its mesh renders in the WebGL view (canvas not blank)', one.drawn > 0.02, `${(100 * one.drawn).toFixed(1)} % drawn`);
  check('its slope histogram shows', one.bars >= 2, `${one.bars} bars`);
  check('its statistics show', one.rows >= 10, `${one.rows} rows`);
  await page.screenshot({ path: join(args.out, 'viewer.png') });

  // A box over the whole map selects several.
  await page.mouse.move(mapBox.x + 5, mapBox.y + 5);
  await page.mouse.down();
  await page.mouse.move(mapBox.x + mapBox.width / 2, mapBox.y + mapBox.height / 2, { steps: 5 });
  await page.mouse.move(mapBox.x + mapBox.width - 5, mapBox.y + mapBox.height - 5, { steps: 5 });
  await page.mouse.up();
  await page.waitForFunction(() => window.atlasViewer.state.selected.length > 1 && document.body.dataset.meshState === 'shown',
    null, { timeout: 60000 });
  const many = await page.evaluate(() => ({
    selected: window.atlasViewer.state.selected.length,
    drawn: window.atlasViewer.view.drawnFraction(),
  }));
  check('a box selects several submaps and renders them', many.selected > 1 && many.drawn > 0.02,
    `${many.selected} selected, ${(100 * many.drawn).toFixed(1)} % drawn`);
  await page.selectOption('#colour-mode', 'class');
  await page.screenshot({ path: join(args.out, 'viewer-box.png') });
  await page.selectOption('#colour-mode', 'slope');
  const chips = await page.evaluate(() => {
    const { state } = window.atlasViewer;
    return [...document.querySelectorAll('#selection-list .chip')].map((chip) => {
      const s = state.byId.get(Number(chip.textContent.replace('#', '')));
      return { cls: s && s.class ? s.class.name : 'unclassified', colour: chip.querySelector('.dot').style.background };
    });
  });
  check('each selected submap\'s chip is in its class\'s colour from class_colours.json',
    chips.length === many.selected && chips.every((c) => c.colour === rgb(CLASS_COLOURS[c.cls])), JSON.stringify(chips));

  // The mesh cache, held to one submap, evicts the others as the next
  // selection is shown, and frees their geometries and materials.
  const evictable = many.selected - 1;
  await page.evaluate(() => {
    const { view } = window.atlasViewer;
    window.freed = { geometries: 0, materials: 0 };
    for (const item of view.shown) {
      for (const { node } of item.meshes) {
        node.geometry.addEventListener('dispose', () => ++window.freed.geometries);
        node.material.addEventListener('dispose', () => ++window.freed.materials);
      }
    }
    window.disposedBefore = view.disposed;
    view.setCacheLimit(1);
  });
  await page.evaluate(() => window.atlasViewer.select([window.atlasViewer.state.selected[0]]));
  await page.waitForFunction((n) => window.atlasViewer.view.disposed - window.disposedBefore >= n &&
    document.body.dataset.meshState === 'shown', evictable, { timeout: 30000 }).catch(() => {});
  const cache = await page.evaluate(() => ({
    size: window.atlasViewer.view.cache.size,
    disposed: window.atlasViewer.view.disposed - window.disposedBefore,
    freed: window.freed,
    drawn: window.atlasViewer.view.drawnFraction(),
  }));
  check(`a mesh cache of one evicts the other ${evictable} submaps and frees their geometries and materials`,
    cache.size === 1 && cache.disposed === evictable && cache.freed.geometries >= evictable &&
      cache.freed.materials >= evictable && cache.drawn > 0.02,
    JSON.stringify(cache));
  await page.evaluate(() => window.atlasViewer.view.setCacheLimit(24));

  // Live: scans pushed now appear without a reload.
  run('bash', [args.push, join(work, 'later'), url, admin], pushEnv);
  await page.waitForSelector(`body[data-footprints="${FIRST + LATER}"]`, { timeout: 60000 }).catch(() => {});
  const live = Number(await page.getAttribute('body', 'data-footprints'));
  check(`scans pushed while the page is open appear without a reload (${FIRST} -> ${FIRST + LATER})`,
    live === FIRST + LATER, `saw ${live}`);

  // Live: an admin re-localizes a submap by half a metre east, one whose box
  // stays inside the atlas extent, so the counts and the extent the poll
  // compares stay the same and only the summary's updated_at tells; its
  // footprint moves without a reload.
  const SHIFT_M = 0.5;
  const summaryOf = async () => (await fetch(`${url}/v1/atlas`, { headers: { Authorization: `Bearer ${operator}` } })).json();
  const extentBefore = (await summaryOf()).extent;
  const edited = await page.evaluate(({ extent, shift }) => {
    const s = window.atlasViewer.state.submaps.find((m) =>
      m.box.min[0] > extent.min[0] && m.box.max[0] + shift < extent.max[0]);
    return s ? { id: s.id, version: s.version, pose: s.pose, x0: s.box.min[0] } : null;
  }, { extent: extentBefore, shift: SHIFT_M });
  let moved = { status: 0, x0: null, sameExtent: false };
  if (edited) {
    const patched = await fetch(`${url}/v1/submaps/${edited.id}/pose`, {
      method: 'PATCH',
      headers: {
        Authorization: `Bearer ${admin}`,
        'Content-Type': 'application/json',
        'If-Match': `"${edited.id}-${edited.version}"`,
      },
      body: JSON.stringify({ t: [edited.pose.t[0] + SHIFT_M, edited.pose.t[1], edited.pose.t[2]], q: edited.pose.q }),
    });
    const xOf = ({ id }) => {
      const s = window.atlasViewer.state.submaps.find((m) => m.id === id);
      return s ? s.box.min[0] : null;
    };
    await page.waitForFunction(({ id, x }) => {
      const s = window.atlasViewer.state.submaps.find((m) => m.id === id);
      return s && Math.abs(s.box.min[0] - x) < 0.01;
    }, { id: edited.id, x: edited.x0 + SHIFT_M }, { timeout: 30000 }).catch(() => {});
    moved = {
      status: patched.status,
      x0: await page.evaluate(xOf, edited),
      sameExtent: JSON.stringify((await summaryOf()).extent) === JSON.stringify(extentBefore),
    };
  }
  check('a pose edit inside the extent moves the footprint without a reload',
    edited && moved.status === 200 && moved.sameExtent && Math.abs(moved.x0 - (edited.x0 + SHIFT_M)) < 0.01,
    `submap ${edited && edited.id}, PATCH ${moved.status}, same extent ${moved.sameExtent}, ` +
    `box x ${edited && edited.x0} -> ${moved.x0}`);

  // Search: a time range up to the middle capture narrows the map; clear widens it again.
  const times = await page.evaluate(() => window.atlasViewer.state.submaps.map((s) => s.captured_at).sort());
  const middle = times[Math.floor(times.length / 2)];
  const expected = times.filter((t) => t < middle).length;
  await page.fill('#q-to', middle.slice(0, 19));
  await page.click('#search button[type="submit"]');
  await page.waitForFunction((n) => document.body.dataset.footprints === String(n), expected, { timeout: 30000 }).catch(() => {});
  const narrowed = Number(await page.getAttribute('body', 'data-footprints'));
  check('a search by time range narrows the footprints', narrowed === expected && expected > 0 && expected < times.length,
    `${narrowed}, expected ${expected} of ${times.length}`);
  await page.selectOption('#q-rover', 'sim-rover-1');
  await page.fill('#q-to', '');
  await page.click('#search button[type="submit"]');
  await page.waitForFunction((n) => document.body.dataset.footprints === String(n), times.length, { timeout: 30000 }).catch(() => {});
  check('a search by rover finds its submaps', Number(await page.getAttribute('body', 'data-footprints')) === times.length);
  // By class: as many footprints as the API's own answer (none, until a
  // classifier has labelled the submaps), and only of that class.
  const api = await (await fetch(`${url}/v1/submaps?class=flat&limit=1000`, {
    headers: { Authorization: `Bearer ${operator}` },
  })).json();
  await page.selectOption('#q-class', 'flat');
  await page.click('#search button[type="submit"]');
  await page.waitForFunction((n) => document.body.dataset.footprints === String(n), api.submaps.length, { timeout: 30000 })
    .catch(() => {});
  const byClass = await page.evaluate(() => window.atlasViewer.state.submaps.map((s) => (s.class ? s.class.name : null)));
  check(`a search by class shows that class only (${api.submaps.length} flat)`,
    byClass.length === api.submaps.length && byClass.every((c) => c === 'flat'), JSON.stringify(byClass));
  await page.click('#q-clear');

  check('the summary poll never overlaps itself (one /v1/atlas request at a time)',
    summaryPolls.total >= 2 && summaryPolls.most === 1, JSON.stringify(summaryPolls));
  check('no console errors, page errors or failed requests', problems.length === 0, problems.join('; '));

  // ---- the login field, on an atlas that needs a token ----------------------
  const anonymous = await browser.newContext({ viewport: { width: 1200, height: 800 } });
  const login = await anonymous.newPage();
  const loginErrors = [];
  login.on('pageerror', (e) => loginErrors.push(e.message));
  await login.goto(`${url}/`);
  await login.waitForSelector('body[data-ready="true"]', { timeout: 60000 });
  const asked = await login.textContent('#message');
  check('without a token the page asks for one', /needs a token/.test(asked), asked);
  await login.fill('#token', operator);
  await login.click('#sign-in');
  await login.waitForSelector(`body[data-footprints="${FIRST + LATER}"]`, { timeout: 30000 }).catch(() => {});
  check('signing in with the operator token shows the atlas',
    Number(await login.getAttribute('body', 'data-footprints')) === FIRST + LATER);
  check('the token is kept in session storage, not in the page URL',
    (await login.evaluate(() => sessionStorage.getItem('terrain-atlas.token'))) === operator && !login.url().includes(operator));
  check('no page errors on the login page', loginErrors.length === 0, loginErrors.join('; '));

  // ---- anonymous reads (as `make run` on loopback): no token at all ----------
  await atlasd.stop();
  port = await atlasd.start(db, ['--allow-anonymous-reads'], (d) => {
    log += d;
  });
  url = `http://127.0.0.1:${port}`;
  const open = await (await browser.newContext({ viewport: { width: 1200, height: 800 } })).newPage();
  const openProblems = [];
  open.on('console', (m) => {
    if (m.type() === 'error') openProblems.push(`console: ${m.text()}`);
  });
  open.on('pageerror', (e) => openProblems.push(`page error: ${e.message}`));
  await open.goto(`${url}/`);
  await open.waitForSelector('body[data-ready="true"]', { timeout: 60000 });
  check('with anonymous reads the page shows the atlas without a token',
    Number(await open.getAttribute('body', 'data-footprints')) === FIRST + LATER && openProblems.length === 0,
    openProblems.join('; '));
  writeFileSync(join(args.out, 'atlasd.log'), log);
}

await finish(main, async () => {
  if (browser) await browser.close().catch(() => {});
  await atlasd.stop();
  rmSync(work, { recursive: true, force: true });
});
