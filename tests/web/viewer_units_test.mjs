// The viewer's pure pieces under node's test runner: the DEM reader, the
// per-cell class map reader, the heading of a pose, the class colours, the
// mesh cache's eviction and the poll's scheduling.
import assert from 'node:assert/strict';
import { readFileSync, readdirSync } from 'node:fs';
import { dirname, join } from 'node:path';
import { test } from 'node:test';
import { fileURLToPath } from 'node:url';

import { classCells } from '../../web/src/cells.js';
import { MAX_COSTMAP_CELLS, costColour, costmapCellM, pickerNames, routeSummary } from '../../web/src/costmap.js';
import { CLASS_COLOURS, CLASS_NAMES, classColour, classOf } from '../../web/src/classes.js';
import { parseEsriAscii } from '../../web/src/dem.js';
import { LruCache } from '../../web/src/lru.js';
import { yawOf } from '../../web/src/map.js';
import { startPolling } from '../../web/src/poll.js';
import { siteReadout } from '../../web/src/site.js';

const webSrc = join(dirname(fileURLToPath(import.meta.url)), '..', '..', 'web', 'src');

test('an ESRI grid reads with its north row first, nodata as NaN and xllcenter shifted by half a cell', () => {
  const dem = parseEsriAscii(
    'ncols 3\nnrows 2\nxllcenter 1\nyllcenter 2\ncellsize 2\nNODATA_value -9999\n' +
      '1 2 3\n4 -9999 6\n',
  );
  assert.equal(dem.ncols, 3);
  assert.equal(dem.nrows, 2);
  assert.equal(dem.x0_m, 0);
  assert.equal(dem.y0_m, 1);
  // row 0 is the southmost: the grid's last line
  assert.deepEqual([...dem.heights.slice(0, 3)].map((v) => (Number.isNaN(v) ? 'nan' : v)), [4, 'nan', 6]);
  assert.deepEqual([...dem.heights.slice(3)], [1, 2, 3]);
  assert.throws(() => parseEsriAscii('ncols 2\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize 1\n1 2\n'), /fewer rows/);
  assert.throws(() => parseEsriAscii('hello'), /header/);
});

test('a class map reads from the ClassMap grid of GET /v1/classification, row 0 the southmost', () => {
  const grid = classCells({
    origin_m: [10, 20], cell_m: 0.5, width: 2, height: 2, legend: ['flat', 'hill', 'obstacles'],
    classes: [0, null, 2, 1], probabilities: [[0.9, 0.05, 0.05], null, [0.1, 0.1, 0.8], [0.2, 0.7, 0.1]],
  });
  assert.deepEqual(grid, [
    { x0: 10, y0: 20, x1: 10.5, y1: 20.5, cls: 'flat', p: [0.9, 0.05, 0.05] },
    { x0: 10, y0: 20.5, x1: 10.5, y1: 21, cls: 'obstacles', p: [0.1, 0.1, 0.8] },
    { x0: 10.5, y0: 20.5, x1: 11, y1: 21, cls: 'hill', p: [0.2, 0.7, 0.1] },
  ]);
});

test('no class map is drawn from null, from a grid of the wrong size, unknown classes or no observed cell', () => {
  assert.equal(classCells(null), null);
  assert.equal(classCells({ origin_m: [0, 0], cell_m: 1, width: 2, height: 2, classes: [0] }), null);
  assert.equal(classCells({ origin_m: [0, 0], cell_m: 1, width: 1, height: 1, classes: [7] }), null);
  assert.equal(classCells({ origin_m: [0, 0], cell_m: 1, width: 1, height: 1, classes: [null] }), null);
  assert.equal(classCells({ origin_m: [0, 0], cell_m: 0, width: 1, height: 1, classes: [0] }), null);
  assert.equal(classCells('cells'), null);
});

test('the heading of a pose is the yaw of the sensor x axis, counter-clockwise from east', () => {
  const at = (deg) => {
    const h = (deg * Math.PI) / 360;
    return { pose: { q: [Math.cos(h), 0, 0, Math.sin(h)] } };
  };
  for (const deg of [0, 45, 90, 135, -90]) {
    assert.ok(Math.abs((yawOf(at(deg)) * 180) / Math.PI - deg) < 1e-9, `${deg}`);
  }
});

test('the class colours are class_colours.json\'s, and no other web source spells one', () => {
  const json = JSON.parse(readFileSync(join(webSrc, 'class_colours.json'), 'utf8'));
  assert.deepEqual(CLASS_COLOURS, json);
  assert.deepEqual(Object.keys(json).sort(), [...CLASS_NAMES, 'unclassified'].sort());
  for (const colour of Object.values(json)) assert.match(colour, /^#[0-9A-Fa-f]{6}$/);
  assert.equal(classOf({ class: { name: 'hill' } }), 'hill');
  assert.equal(classOf({ class: null }), 'unclassified');
  assert.equal(classColour('obstacles'), json.obstacles);
  assert.equal(classColour('lava'), json.unclassified);
  for (const file of readdirSync(webSrc)) {
    if (file === 'class_colours.json') continue;
    const text = readFileSync(join(webSrc, file), 'utf8').toLowerCase();
    for (const [name, colour] of Object.entries(json)) {
      assert.ok(!text.includes(colour.toLowerCase()), `${file} spells ${name}'s colour ${colour}`);
      assert.ok(!new RegExp(`--${name}\\s*:`).test(text), `${file} sets --${name} itself`);
    }
  }
});

test('the mesh cache evicts the least recently used entries past its limit, handing each to onEvict once', () => {
  const evicted = [];
  const cache = new LruCache(2, { onEvict: (key, value) => evicted.push([key, value]) });
  cache.set('a', 1);
  cache.set('b', 2);
  assert.equal(cache.get('a'), 1); // a is now the most recent
  cache.set('c', 3);
  assert.deepEqual(evicted, [['b', 2]]);
  assert.deepEqual(cache.keys(), ['a', 'c']);
  assert.equal(cache.get('b'), undefined);
  cache.setLimit(1);
  assert.deepEqual(evicted, [['b', 2], ['a', 1]]);
  assert.equal(cache.size, 1);
  assert.equal(cache.delete('c'), true); // the caller keeps it: no onEvict
  assert.equal(evicted.length, 2);
  assert.throws(() => new LruCache(0), RangeError);
});

test('the mesh cache keeps entries in use past its limit and evicts them once they are not', () => {
  const inUse = new Set(['a', 'b']);
  const evicted = [];
  const cache = new LruCache(1, { canEvict: (key) => !inUse.has(key), onEvict: (key) => evicted.push(key) });
  cache.set('a', 1);
  cache.set('b', 2);
  assert.equal(cache.size, 2);
  cache.set('c', 3);
  assert.deepEqual(evicted, ['c']);
  inUse.clear();
  cache.evict();
  assert.deepEqual(evicted, ['c', 'a']);
  assert.deepEqual(cache.keys(), ['b']);
});

// A scheduler the test drives by hand: nothing runs until it says so.
function manualClock() {
  const pending = new Map();
  let next = 1;
  return {
    pending,
    schedule: (fn, ms) => {
      const id = next++;
      pending.set(id, { fn, ms });
      return id;
    },
    cancel: (id) => pending.delete(id),
    async fire() {
      assert.equal(pending.size, 1, 'exactly one poll is scheduled');
      const [[id, { fn }]] = [...pending];
      pending.delete(id);
      await fn();
    },
  };
}

test('a poll is scheduled only after the previous one has finished, whatever it took, and stops', async () => {
  const clock = manualClock();
  let running = 0;
  let most = 0;
  let release = null;
  const poller = startPolling(
    async () => {
      ++running;
      most = Math.max(most, running);
      await new Promise((resolve) => (release = resolve));
      --running;
    },
    3000,
    { schedule: clock.schedule, cancel: clock.cancel },
  );
  assert.equal(clock.pending.size, 1);
  assert.equal([...clock.pending.values()][0].ms, 3000);
  const first = clock.fire();
  await Promise.resolve();
  // The first poll hangs: no second one is scheduled meanwhile.
  assert.equal(poller.state.running, true);
  assert.equal(clock.pending.size, 0);
  release();
  await first;
  assert.equal(clock.pending.size, 1);
  const second = clock.fire();
  await Promise.resolve();
  release();
  await second;
  assert.equal(most, 1);
  assert.equal(poller.state.calls, 2);
  poller.stop();
  assert.equal(clock.pending.size, 0);
});

test('a poll that throws is reported and the next one is still scheduled', async () => {
  const clock = manualClock();
  const errors = [];
  const poller = startPolling(
    async () => {
      throw new Error('atlas away');
    },
    1000,
    { schedule: clock.schedule, cancel: clock.cancel, onError: (e) => errors.push(e.message) },
  );
  await clock.fire();
  assert.deepEqual(errors, ['atlas away']);
  assert.equal(clock.pending.size, 1);
  poller.stop();
});

test("the readout gives the site CRS's coordinates from the site's affine readout, none without a site", () => {
  const site = {
    readout: {
      crs: 'IAU_2015:49900',
      axes: ['Lat', 'Lon'],
      units: ['degree', 'degree'],
      origin: [18.4447, 77.4508],
      d_dx: [0, 1e-5],
      d_dy: [2e-5, 0],
    },
  };
  assert.equal(siteReadout(site, 10, 5), 'IAU_2015:49900  Lat 18.4448000°  Lon 77.4509000°');
  const utm = { readout: { crs: 'EPSG:32618', axes: ['E', 'N'], units: ['metre', 'metre'], origin: [625000, 5042000], d_dx: [1, 0], d_dy: [0, 1] } };
  assert.equal(siteReadout(utm, 1.5, -2), 'EPSG:32618  E 625001.50 m  N 5041998.00 m');
  assert.equal(siteReadout(null, 1, 2), '');
  assert.equal(siteReadout({}, 1, 2), '');
});

test('the cost layer asks for 0.1 m cells where they fit and a multiple of 0.1 m where not', () => {
  assert.equal(costmapCellM({ x0: 0, y0: 0, x1: 40, y1: 40 }), 0.1);
  const site = costmapCellM({ x0: 0, y0: 0, x1: 60, y1: 30 });
  assert.equal(site, 0.1);
  const big = costmapCellM({ x0: 0, y0: 0, x1: 1000, y1: 1000 });
  assert.equal(big, 2);
  assert.ok(((1000 / big) * 1000) / big <= MAX_COSTMAP_CELLS);
});

test('costs colour from green to red, lethal dark, unknown transparent', () => {
  assert.deepEqual(costColour(null), [0, 0, 0, 0]);
  assert.equal(costColour(1)[3], 230);
  const free = costColour(0);
  const half = costColour(0.5);
  const near = costColour(0.99);
  assert.ok(free[1] > free[0]);
  assert.equal(half[0], 255);
  assert.ok(near[0] > near[1]);
});

test("a route's summary names its length, slope, pitch, step and unknown share", () => {
  const line = routeSummary({
    length_m: 12.345,
    max_slope_deg: 9.87,
    max_pitch_deg: 4.2,
    max_step_m: 0.051,
    unknown_share: 0.25,
  });
  assert.match(line, /12\.3 m/);
  assert.match(line, /slope ≤ 9\.9°/);
  assert.match(line, /step ≤ 0\.05 m/);
  assert.match(line, /unknown 25 %/);
  assert.doesNotMatch(line, /profile/);
  assert.match(routeSummary({ length_m: 1, profile: 'scout' }), / · profile scout$/);
});

test('the profile picker lists the shipped default first, then the others by name', () => {
  assert.deepEqual(pickerNames([]), ['default']);
  assert.deepEqual(pickerNames(['scout', 'default', 'heavy', 'scout']), ['default', 'heavy', 'scout']);
});
