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

test('a class map reads from a grid of names or indices, and from a list of cells', () => {
  const grid = classCells({ x0_m: 10, y0_m: 20, cell_m: 0.5, ncols: 2, nrows: 2, classes: ['flat', null, 2, 'hill'] });
  assert.deepEqual(grid, [
    { x0: 10, y0: 20, x1: 10.5, y1: 20.5, cls: 'flat' },
    { x0: 10, y0: 20.5, x1: 10.5, y1: 21, cls: 'obstacles' },
    { x0: 10.5, y0: 20.5, x1: 11, y1: 21, cls: 'hill' },
  ]);
  const list = classCells([{ x_m: 1, y_m: 2, cell_m: 2, class: 'hill' }, { min: [0, 0], max: [1, 1], class: { name: 'flat' } }]);
  assert.deepEqual(list, [
    { x0: 0, y0: 1, x1: 2, y1: 3, cls: 'hill' },
    { x0: 0, y0: 0, x1: 1, y1: 1, cls: 'flat' },
  ]);
});

test('no class map is drawn from null, from a grid of the wrong size or from unknown classes', () => {
  assert.equal(classCells(null), null);
  assert.equal(classCells({ x0_m: 0, y0_m: 0, cell_m: 1, ncols: 2, nrows: 2, classes: ['flat'] }), null);
  assert.equal(classCells([{ x: 0, y: 0, size: 1, class: 'lava' }]), null);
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
