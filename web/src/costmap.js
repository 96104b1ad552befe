// The traversability layer: GET /v1/costmap (the CostMap schema of
// api/openapi.json) drawn as an image, and the routes of GET /v1/route.

// The most cells the layer asks for: the answer stays a few MB.
export const MAX_COSTMAP_CELLS = 250000;

// The cell size to ask for over a W rectangle: 0.1 m where that fits in
// MAX_COSTMAP_CELLS, else the smallest multiple of 0.1 m that does.
export function costmapCellM(extent) {
  const area = Math.max(extent.x1 - extent.x0, 0.1) * Math.max(extent.y1 - extent.y0, 0.1);
  const tenths = Math.ceil(Math.sqrt(area / MAX_COSTMAP_CELLS) / 0.1 - 1e-9);
  return Math.max(1, tenths) / 10;
}

// RGBA of a cost: free green through yellow to red, lethal (1) a dark red,
// unknown (null) transparent.
export function costColour(cost) {
  if (cost === null || !Number.isFinite(cost)) return [0, 0, 0, 0];
  if (cost >= 1) return [90, 0, 20, 230];
  const c = Math.max(0, cost);
  const r = Math.round(c < 0.5 ? 510 * c : 255);
  const g = Math.round(c < 0.5 ? 200 : 200 * (1 - c) * 2);
  return [r, g, 40, 170];
}

// A canvas of the map's cells, north row on top, or null for an answer
// without cells.
export function costmapCanvas(map) {
  if (!map || !Number.isInteger(map.cols) || !Number.isInteger(map.rows)) return null;
  if (!Array.isArray(map.cost) || map.cost.length !== map.cols * map.rows || map.cost.length === 0) return null;
  const canvas = document.createElement('canvas');
  canvas.width = map.cols;
  canvas.height = map.rows;
  const ctx = canvas.getContext('2d');
  const image = ctx.createImageData(map.cols, map.rows);
  for (let r = 0; r < map.rows; ++r) {
    for (let c = 0; c < map.cols; ++c) {
      const [R, G, B, A] = costColour(map.cost[r * map.cols + c]);
      const o = ((map.rows - 1 - r) * map.cols + c) * 4;
      image.data[o] = R;
      image.data[o + 1] = G;
      image.data[o + 2] = B;
      image.data[o + 3] = A;
    }
  }
  ctx.putImageData(image, 0, 0);
  return canvas;
}

// One line of a route's properties for the operator.
export function routeSummary(properties) {
  const p = properties || {};
  const f = (v, digits) => (Number.isFinite(v) ? v.toFixed(digits) : '?');
  return (
    `${f(p.length_m, 1)} m · slope ≤ ${f(p.max_slope_deg, 1)}° · pitch ≤ ${f(p.max_pitch_deg, 1)}° · ` +
    `step ≤ ${f(p.max_step_m, 2)} m · unknown ${f(100 * (p.unknown_share ?? NaN), 0)} %` +
    (typeof p.profile === 'string' ? ` · profile ${p.profile}` : '')
  );
}

// The picker's names: the shipped default first, then the atlas's other
// profiles by name.
export function pickerNames(profiles) {
  return ['default', ...[...new Set(profiles)].filter((n) => n !== 'default').sort()];
}
