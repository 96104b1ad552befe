// The slope histogram of a submap as an SVG bar chart: the area fraction per
// slope bin of the stored (decimated) mesh as bars, the full-resolution
// mesh's as an outline, so the two can be compared bin for bin.

const NS = 'http://www.w3.org/2000/svg';

function el(name, attrs, text) {
  const e = document.createElementNS(NS, name);
  for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, String(v));
  if (text !== undefined) e.textContent = text;
  return e;
}

// `histogram` {bin_deg, counts, area_fraction}, `full` the same or null.
export function drawHistogram(svg, histogram, full) {
  svg.replaceChildren();
  const W = 360;
  const H = 170;
  const left = 30;
  const right = 6;
  const top = 8;
  const bottom = 22;
  if (!histogram || !histogram.area_fraction || !histogram.area_fraction.length) {
    svg.append(el('text', { x: W / 2, y: H / 2, 'text-anchor': 'middle' }, 'no histogram'));
    return 0;
  }
  const values = histogram.area_fraction;
  const fullValues =
    full && full.area_fraction && full.area_fraction.length === values.length ? full.area_fraction : null;
  const n = values.length;
  const peak = Math.max(...values, ...(fullValues || [0]), 1e-9);
  // Round ticks: the smallest step that needs at most five of them.
  const step = [0.02, 0.05, 0.1, 0.2, 0.25].find((t) => peak / t <= 5) ?? 0.25;
  const ticks = Math.max(1, Math.ceil(peak / step - 1e-9));
  const ymax = ticks * step;
  const pw = W - left - right;
  const ph = H - top - bottom;
  const bw = pw / n;
  const y = (v) => top + ph - (v / ymax) * ph;

  for (let k = 0; k <= ticks; ++k) {
    const v = k * step;
    svg.append(el('line', { x1: left, x2: W - right, y1: y(v), y2: y(v) }));
    svg.append(el('text', { x: left - 3, y: y(v) + 3, 'text-anchor': 'end' }, `${Math.round(v * 100)}%`));
  }
  let bars = 0;
  values.forEach((v, i) => {
    const h = Math.max(0, top + ph - y(v));
    const bar = el('rect', {
      class: 'bar',
      x: left + i * bw + 0.5,
      y: top + ph - h,
      width: Math.max(bw - 1, 0.5),
      height: h,
    });
    const count = histogram.counts ? histogram.counts[i] : undefined;
    bar.append(
      el(
        'title',
        {},
        `${i * histogram.bin_deg}–${(i + 1) * histogram.bin_deg}°: ${(v * 100).toFixed(1)} % of the area` +
          (count !== undefined ? `, ${count} triangles` : ''),
      ),
    );
    svg.append(bar);
    if (h > 0) ++bars;
  });
  if (fullValues) {
    let d = `M ${left} ${y(0)}`;
    fullValues.forEach((v, i) => {
      d += ` L ${left + i * bw} ${y(v)} L ${left + (i + 1) * bw} ${y(v)}`;
    });
    d += ` L ${left + n * bw} ${y(0)}`;
    svg.append(el('path', { class: 'full', d }));
  }
  const every = n > 12 ? 3 : 1;
  for (let i = 0; i <= n; i += every) {
    svg.append(el('text', { x: left + i * bw, y: H - 8, 'text-anchor': 'middle' }, `${i * histogram.bin_deg}°`));
  }
  return bars;
}
