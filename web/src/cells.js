// The per-cell class map of GET /v1/classification (`cells`, the ClassMap
// schema of api/openapi.json), as rectangles to draw: a grid with origin_m
// (the south-west corner of cell 0), cell_m, width x height cells, row 0 the
// southmost, and per cell a class index into `legend` (0 flat, 1 hill,
// 2 obstacles) or null where no submap observed it.

import { CLASS_NAMES } from './classes.js';

// [{x0, y0, x1, y1, cls, p}] in W metres (p: the cell's class
// probabilities), or null when `cells` holds no observed cell.
export function classCells(cells) {
  if (!cells || typeof cells !== 'object' || Array.isArray(cells)) return null;
  const { width, height, cell_m, origin_m, classes } = cells;
  const legend = Array.isArray(cells.legend) ? cells.legend : CLASS_NAMES;
  if (![width, height, cell_m].every(Number.isFinite) || !(cell_m > 0)) return null;
  if (!Array.isArray(origin_m) || !origin_m.slice(0, 2).every(Number.isFinite)) return null;
  if (!Array.isArray(classes) || classes.length !== width * height) return null;
  const probabilities = Array.isArray(cells.probabilities) ? cells.probabilities : [];
  const out = [];
  for (let r = 0; r < height; ++r) {
    for (let c = 0; c < width; ++c) {
      const i = r * width + c;
      const cls = Number.isInteger(classes[i]) ? legend[classes[i]] : null;
      if (!CLASS_NAMES.includes(cls)) continue;
      const x = origin_m[0] + c * cell_m;
      const y = origin_m[1] + r * cell_m;
      out.push({ x0: x, y0: y, x1: x + cell_m, y1: y + cell_m, cls, p: probabilities[i] ?? null });
    }
  }
  return out.length ? out : null;
}
