// The viewer's pure pieces under node's test runner: the DEM reader, the
// per-cell class map reader and the heading of a pose.
import assert from 'node:assert/strict';
import { test } from 'node:test';

import { classCells } from '../../web/src/cells.js';
import { parseEsriAscii } from '../../web/src/dem.js';
import { yawOf } from '../../web/src/map.js';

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
