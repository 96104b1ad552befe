// The per-cell class map of GET /v1/classification (`cells`), as rectangles
// to draw. The route answers `cells: null` until per-cell classification
// lands, so this reads the shapes such a map is likely to take and returns
// null for anything else (the page then hides the layer):
//   a grid   {x0_m, y0_m, cell_m, ncols, nrows, classes | values | cells: [...]}
//            row 0 the southmost row, as the DEM; an entry a class name, a
//            class index (0 flat, 1 hill, 2 obstacles) or null
//   a list   [{x_m|x, y_m|y, cell_m|size, class|name}, ...] (cell centres) or
//            [{min: [x, y], max: [x, y], class}, ...]

export const CLASS_NAMES = ['flat', 'hill', 'obstacles'];

function className(v) {
  if (v === null || v === undefined) return null;
  if (typeof v === 'number') return CLASS_NAMES[v] ?? null;
  if (typeof v === 'string') return CLASS_NAMES.includes(v) ? v : null;
  if (typeof v === 'object') return className(v.name ?? v.class ?? null);
  return null;
}

// [{x0, y0, x1, y1, cls}] in W metres, or null when `cells` holds no map.
export function classCells(cells) {
  if (!cells) return null;
  const out = [];
  if (Array.isArray(cells)) {
    for (const c of cells) {
      if (!c || typeof c !== 'object') continue;
      const cls = className(c.class ?? c.name ?? c.terrain_class);
      if (!cls) continue;
      if (Array.isArray(c.min) && Array.isArray(c.max)) {
        out.push({ x0: c.min[0], y0: c.min[1], x1: c.max[0], y1: c.max[1], cls });
      } else {
        const x = c.x_m ?? c.x;
        const y = c.y_m ?? c.y;
        const s = c.cell_m ?? c.size_m ?? c.size;
        if ([x, y, s].every(Number.isFinite)) out.push({ x0: x - s / 2, y0: y - s / 2, x1: x + s / 2, y1: y + s / 2, cls });
      }
    }
    return out.length ? out : null;
  }
  if (typeof cells === 'object') {
    const { ncols, nrows, cell_m } = cells;
    const x0 = cells.x0_m ?? (cells.origin && cells.origin[0]);
    const y0 = cells.y0_m ?? (cells.origin && cells.origin[1]);
    const values = cells.classes ?? cells.values ?? cells.cells ?? cells.class;
    if (![ncols, nrows, cell_m, x0, y0].every(Number.isFinite) || !Array.isArray(values)) return null;
    const flat = Array.isArray(values[0]) ? values.flat() : values;
    if (flat.length !== ncols * nrows) return null;
    for (let r = 0; r < nrows; ++r) {
      for (let c = 0; c < ncols; ++c) {
        const cls = className(flat[r * ncols + c]);
        if (!cls) continue;
        const x = x0 + c * cell_m;
        const y = y0 + r * cell_m;
        out.push({ x0: x, y0: y, x1: x + cell_m, y1: y + cell_m, cls });
      }
    }
    return out.length ? out : null;
  }
  return null;
}
