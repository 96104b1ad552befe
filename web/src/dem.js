// The coarse DEM (GET /v1/dem, an ESRI ASCII grid) and its hillshade.

// {x0_m, y0_m, cell_m, ncols, nrows, heights: Float32Array} with row 0 the
// SOUTHMOST row (as ta::DemGrid, ta/core/dem_grid.hpp), NaN for nodata.
// Throws on a grid it cannot read.
export function parseEsriAscii(text) {
  const lines = text.split(/\r?\n/);
  const header = {};
  let i = 0;
  for (; i < lines.length; ++i) {
    const line = lines[i].trim();
    if (!line) continue;
    const m = /^([A-Za-z_]+)\s+(\S+)$/.exec(line);
    if (!m) break;
    header[m[1].toLowerCase()] = Number(m[2]);
  }
  const ncols = header.ncols;
  const nrows = header.nrows;
  const cell = header.cellsize;
  if (!(ncols > 0 && nrows > 0 && cell > 0)) throw new Error('DEM: bad ESRI ASCII header');
  const x0 = header.xllcorner ?? header.xllcenter - cell / 2;
  const y0 = header.yllcorner ?? header.yllcenter - cell / 2;
  const nodata = header.nodata_value;
  const heights = new Float32Array(ncols * nrows);
  let row = nrows - 1; // the first data line is the north row
  for (; i < lines.length && row >= 0; ++i) {
    const line = lines[i].trim();
    if (!line) continue;
    const values = line.split(/\s+/);
    for (let c = 0; c < ncols; ++c) {
      const v = Number(values[c]);
      heights[row * ncols + c] = v === nodata || !Number.isFinite(v) ? NaN : v;
    }
    --row;
  }
  if (row >= 0) throw new Error('DEM: fewer rows than nrows');
  return { x0_m: x0, y0_m: y0, cell_m: cell, ncols, nrows, heights };
}

// A canvas of ncols x nrows pixels, north up: a hillshade (sun from the
// north-west, 45 degrees up) over a muted hypsometric tint, nodata
// transparent.
export function hillshadeCanvas(dem) {
  const { ncols, nrows, heights, cell_m } = dem;
  const canvas = document.createElement('canvas');
  canvas.width = ncols;
  canvas.height = nrows;
  const ctx = canvas.getContext('2d');
  const image = ctx.createImageData(ncols, nrows);
  let lo = Infinity;
  let hi = -Infinity;
  for (const h of heights) {
    if (Number.isFinite(h)) {
      lo = Math.min(lo, h);
      hi = Math.max(hi, h);
    }
  }
  const span = hi > lo ? hi - lo : 1;
  const at = (c, r) => {
    const cc = Math.min(ncols - 1, Math.max(0, c));
    const rr = Math.min(nrows - 1, Math.max(0, r));
    const h = heights[rr * ncols + cc];
    return Number.isFinite(h) ? h : heights[r * ncols + c];
  };
  const azimuth = (315 * Math.PI) / 180;
  const altitude = (45 * Math.PI) / 180;
  const sx = Math.sin(azimuth) * Math.cos(altitude);
  const sy = Math.cos(azimuth) * Math.cos(altitude);
  const sz = Math.sin(altitude);
  const exaggeration = 2;
  for (let r = 0; r < nrows; ++r) {
    for (let c = 0; c < ncols; ++c) {
      const h = heights[r * ncols + c];
      const p = ((nrows - 1 - r) * ncols + c) * 4; // image row 0 is north
      if (!Number.isFinite(h)) {
        image.data[p + 3] = 0;
        continue;
      }
      const dzdx = ((at(c + 1, r) - at(c - 1, r)) / (2 * cell_m)) * exaggeration;
      const dzdy = ((at(c, r + 1) - at(c, r - 1)) / (2 * cell_m)) * exaggeration;
      // The surface normal (-dz/dx, -dz/dy, 1), normalized, against the sun.
      const n = Math.hypot(dzdx, dzdy, 1);
      const shade = Math.max(0, (-dzdx * sx - dzdy * sy + sz) / n);
      const t = (h - lo) / span;
      // low: dusty brown, high: pale sand
      const base = [92 + 90 * t, 78 + 78 * t, 66 + 60 * t];
      const k = 0.35 + 0.85 * shade;
      image.data[p] = Math.min(255, base[0] * k);
      image.data[p + 1] = Math.min(255, base[1] * k);
      image.data[p + 2] = Math.min(255, base[2] * k);
      image.data[p + 3] = 255;
    }
  }
  ctx.putImageData(image, 0, 0);
  return { canvas, lo, hi };
}
