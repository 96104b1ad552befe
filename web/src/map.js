// The site map: a 2D canvas in the site frame W (x east to the right, y
// north up, metres) with the DEM's hillshade, the per-cell class map, the
// submaps' footprints (the xy rectangle of their W box) coloured by class,
// and the rover poses with their headings. Click picks a footprint, a drag
// selects every footprint meeting the box; the wheel zooms, right-drag pans.

import { classColour, classOf } from './classes.js';

// The rover's heading in W: the yaw of the sensor's x axis, radians from +x
// (east) counter-clockwise, from the pose quaternion (w, x, y, z).
export function yawOf(submap) {
  const [w, x, y, z] = submap.pose.q;
  return Math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z));
}

function footprint(s) {
  return { x0: s.box.min[0], y0: s.box.min[1], x1: s.box.max[0], y1: s.box.max[1] };
}

export class SiteMap {
  constructor(canvas, { onSelect, onReadout } = {}) {
    this.canvas = canvas;
    this.ctx = canvas.getContext('2d');
    this.onSelect = onSelect || (() => {});
    this.onReadout = onReadout || (() => {});
    this.dem = null;
    this.hillshade = null;
    this.submaps = [];
    this.cells = null;
    this.selected = new Set();
    this.layers = { hillshade: true, footprints: true, poses: true, cells: false, cost: false };
    this.costmap = null; // {canvas, x0, y0, x1, y1}
    this.route = null; // {points: [[x, y], ...], ends: [[x, y], ...]}
    this.onPoint = null; // route mode: clicks give W points here instead of selecting
    this.view = null; // {cx, cy, scale}: W centre and pixels per metre
    this.drag = null;
    this.pending = false;
    new ResizeObserver(() => this.resize()).observe(canvas);
    this.bindEvents();
    this.resize();
  }

  setDem(dem, hillshade) {
    this.dem = dem;
    this.hillshade = hillshade;
    if (!this.userMoved) this.view = null;
    this.redraw();
  }

  setSubmaps(submaps) {
    const first = this.submaps.length === 0;
    this.submaps = submaps;
    if (first && !this.userMoved) this.view = null;
    this.redraw();
  }

  setCells(cells) {
    this.cells = cells;
    this.redraw();
  }

  // The cost layer: a canvas of cols x rows cells covering [x0, x1] x [y0, y1].
  setCostmap(costmap) {
    this.costmap = costmap;
    this.redraw();
  }

  setRoute(route) {
    this.route = route;
    this.redraw();
  }

  setSelection(ids) {
    this.selected = new Set(ids);
    this.redraw();
  }

  setLayer(name, on) {
    this.layers[name] = on;
    this.redraw();
  }

  // The W rectangle worth showing: the DEM's, grown to every footprint.
  extent() {
    let x0 = Infinity;
    let y0 = Infinity;
    let x1 = -Infinity;
    let y1 = -Infinity;
    const grow = (a, b, c, d) => {
      x0 = Math.min(x0, a);
      y0 = Math.min(y0, b);
      x1 = Math.max(x1, c);
      y1 = Math.max(y1, d);
    };
    if (this.dem) {
      const d = this.dem;
      grow(d.x0_m, d.y0_m, d.x0_m + d.ncols * d.cell_m, d.y0_m + d.nrows * d.cell_m);
    }
    for (const s of this.submaps) {
      const f = footprint(s);
      grow(f.x0, f.y0, f.x1, f.y1);
    }
    if (!Number.isFinite(x0)) return { x0: 0, y0: 0, x1: 60, y1: 30 };
    return { x0, y0, x1, y1 };
  }

  fit() {
    const e = this.extent();
    const w = this.canvas.clientWidth || 1;
    const h = this.canvas.clientHeight || 1;
    const pad = 24;
    const scale = Math.min((w - 2 * pad) / Math.max(e.x1 - e.x0, 1e-3), (h - 2 * pad) / Math.max(e.y1 - e.y0, 1e-3));
    this.view = { cx: (e.x0 + e.x1) / 2, cy: (e.y0 + e.y1) / 2, scale: Math.max(scale, 1e-3) };
  }

  toScreen(x, y) {
    const v = this.view;
    return [(x - v.cx) * v.scale + this.canvas.clientWidth / 2, this.canvas.clientHeight / 2 - (y - v.cy) * v.scale];
  }

  toWorld(px, py) {
    const v = this.view;
    return [(px - this.canvas.clientWidth / 2) / v.scale + v.cx, (this.canvas.clientHeight / 2 - py) / v.scale + v.cy];
  }

  resize() {
    const dpr = window.devicePixelRatio || 1;
    const w = Math.max(1, Math.round(this.canvas.clientWidth * dpr));
    const h = Math.max(1, Math.round(this.canvas.clientHeight * dpr));
    if (this.canvas.width !== w || this.canvas.height !== h) {
      this.canvas.width = w;
      this.canvas.height = h;
      if (!this.userMoved) this.view = null;
    }
    this.redraw();
  }

  redraw() {
    if (this.pending) return;
    this.pending = true;
    requestAnimationFrame(() => {
      this.pending = false;
      this.draw();
    });
  }

  // Footprints containing W (x, y), the nearest rover position first.
  pick(x, y) {
    const hits = this.submaps.filter((s) => {
      const f = footprint(s);
      return x >= f.x0 && x <= f.x1 && y >= f.y0 && y <= f.y1;
    });
    const d = (s) => Math.hypot(s.pose.t[0] - x, s.pose.t[1] - y);
    return hits.sort((a, b) => d(a) - d(b));
  }

  // Footprints meeting the W rectangle.
  within(x0, y0, x1, y1) {
    return this.submaps.filter((s) => {
      const f = footprint(s);
      return f.x1 >= x0 && f.x0 <= x1 && f.y1 >= y0 && f.y0 <= y1;
    });
  }

  bindEvents() {
    const c = this.canvas;
    const local = (e) => {
      const r = c.getBoundingClientRect();
      return [e.clientX - r.left, e.clientY - r.top];
    };
    c.addEventListener('contextmenu', (e) => e.preventDefault());
    c.addEventListener('mousedown', (e) => {
      if (!this.view) this.fit();
      const [px, py] = local(e);
      this.drag = { mode: e.button === 0 ? 'box' : 'pan', x0: px, y0: py, x1: px, y1: py, view: { ...this.view } };
    });
    window.addEventListener('mousemove', (e) => {
      const [px, py] = local(e);
      if (this.view && px >= 0 && py >= 0 && px <= c.clientWidth && py <= c.clientHeight) {
        const [x, y] = this.toWorld(px, py);
        this.onReadout(x, y);
      }
      if (!this.drag) return;
      this.drag.x1 = px;
      this.drag.y1 = py;
      if (this.drag.mode === 'pan') {
        const v = this.drag.view;
        this.view = { ...v, cx: v.cx - (px - this.drag.x0) / v.scale, cy: v.cy + (py - this.drag.y0) / v.scale };
        this.userMoved = true;
      }
      this.redraw();
    });
    window.addEventListener('mouseup', (e) => {
      const d = this.drag;
      if (!d) return;
      this.drag = null;
      this.redraw();
      if (d.mode !== 'box') return;
      const moved = Math.hypot(d.x1 - d.x0, d.y1 - d.y0) > 4;
      if (!moved && this.onPoint) {
        const [x, y] = this.toWorld(d.x0, d.y0);
        this.onPoint(x, y);
        return;
      }
      if (!moved) {
        const [x, y] = this.toWorld(d.x0, d.y0);
        const hits = this.pick(x, y);
        this.onSelect(hits.length ? [hits[0].id] : [], { additive: e.shiftKey });
      } else {
        const [ax, ay] = this.toWorld(d.x0, d.y0);
        const [bx, by] = this.toWorld(d.x1, d.y1);
        const hits = this.within(Math.min(ax, bx), Math.min(ay, by), Math.max(ax, bx), Math.max(ay, by));
        this.onSelect(
          hits.map((s) => s.id),
          { additive: e.shiftKey, box: true },
        );
      }
    });
    c.addEventListener(
      'wheel',
      (e) => {
        e.preventDefault();
        if (!this.view) this.fit();
        const [px, py] = local(e);
        const [x, y] = this.toWorld(px, py);
        const k = Math.exp(-e.deltaY * 0.0015);
        const v = this.view;
        const scale = Math.min(Math.max(v.scale * k, 0.5), 2000);
        // keep the point under the cursor where it is
        this.view = {
          scale,
          cx: x - (px - c.clientWidth / 2) / scale,
          cy: y + (py - c.clientHeight / 2) / scale,
        };
        this.userMoved = true;
        this.redraw();
      },
      { passive: false },
    );
    c.addEventListener('dblclick', () => {
      this.userMoved = false;
      this.view = null;
      this.redraw();
    });
  }

  draw() {
    const ctx = this.ctx;
    const dpr = window.devicePixelRatio || 1;
    const w = this.canvas.clientWidth;
    const h = this.canvas.clientHeight;
    if (!this.view) this.fit();
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    ctx.fillStyle = '#101318';
    ctx.fillRect(0, 0, w, h);

    if (this.dem && this.hillshade && this.layers.hillshade) {
      const d = this.dem;
      const [sx0, sy0] = this.toScreen(d.x0_m, d.y0_m + d.nrows * d.cell_m);
      const [sx1, sy1] = this.toScreen(d.x0_m + d.ncols * d.cell_m, d.y0_m);
      ctx.imageSmoothingEnabled = true;
      ctx.imageSmoothingQuality = 'high';
      ctx.drawImage(this.hillshade, sx0, sy0, sx1 - sx0, sy1 - sy0);
    }
    this.drawGrid(ctx, w, h);

    if (this.cells && this.layers.cells) {
      ctx.globalAlpha = 0.5;
      for (const cell of this.cells) {
        const [ax, ay] = this.toScreen(cell.x0, cell.y1);
        const [bx, by] = this.toScreen(cell.x1, cell.y0);
        ctx.fillStyle = classColour(cell.cls);
        ctx.fillRect(ax, ay, bx - ax + 0.5, by - ay + 0.5);
      }
      ctx.globalAlpha = 1;
    }

    if (this.costmap && this.layers.cost) {
      const m = this.costmap;
      const [ax, ay] = this.toScreen(m.x0, m.y1);
      const [bx, by] = this.toScreen(m.x1, m.y0);
      ctx.imageSmoothingEnabled = false;
      ctx.drawImage(m.canvas, ax, ay, bx - ax, by - ay);
    }

    if (this.layers.footprints) {
      for (const s of this.submaps) {
        if (this.selected.has(s.id)) continue;
        this.drawFootprint(ctx, s, false);
      }
      for (const s of this.submaps) {
        if (this.selected.has(s.id)) this.drawFootprint(ctx, s, true);
      }
    }
    if (this.layers.poses) {
      for (const s of this.submaps) this.drawPose(ctx, s);
    }
    if (this.route) this.drawRoute(ctx);
    if (this.drag && this.drag.mode === 'box' && !this.onPoint) {
      const d = this.drag;
      ctx.strokeStyle = '#5fb3f0';
      ctx.fillStyle = 'rgba(95,179,240,0.12)';
      ctx.setLineDash([5, 3]);
      ctx.lineWidth = 1;
      ctx.fillRect(d.x0, d.y0, d.x1 - d.x0, d.y1 - d.y0);
      ctx.strokeRect(d.x0, d.y0, d.x1 - d.x0, d.y1 - d.y0);
      ctx.setLineDash([]);
    }
    this.drawScale(ctx, w, h);
  }

  drawFootprint(ctx, s, selected) {
    const f = footprint(s);
    const [ax, ay] = this.toScreen(f.x0, f.y1);
    const [bx, by] = this.toScreen(f.x1, f.y0);
    const colour = classColour(classOf(s));
    // Unselected footprints are outlines only: a campaign's dozens overlap,
    // and fills would pile up into a veil over the hillshade.
    if (selected) {
      ctx.globalAlpha = 0.18;
      ctx.fillStyle = colour;
      ctx.fillRect(ax, ay, bx - ax, by - ay);
    }
    ctx.globalAlpha = selected ? 1 : 0.45;
    ctx.strokeStyle = selected ? '#ffffff' : colour;
    ctx.lineWidth = selected ? 2 : 1;
    ctx.strokeRect(ax + 0.5, ay + 0.5, bx - ax, by - ay);
    ctx.globalAlpha = 1;
  }

  drawRoute(ctx) {
    const { points = [], ends = [] } = this.route;
    if (points.length >= 2) {
      ctx.strokeStyle = '#5fb3f0';
      ctx.lineWidth = 3;
      ctx.beginPath();
      points.forEach(([x, y], i) => {
        const [sx, sy] = this.toScreen(x, y);
        if (i === 0) ctx.moveTo(sx, sy);
        else ctx.lineTo(sx, sy);
      });
      ctx.stroke();
    }
    for (const [x, y] of ends) {
      const [sx, sy] = this.toScreen(x, y);
      ctx.fillStyle = '#ffffff';
      ctx.strokeStyle = '#0b0d10';
      ctx.beginPath();
      ctx.arc(sx, sy, 5, 0, 2 * Math.PI);
      ctx.fill();
      ctx.stroke();
    }
  }

  drawPose(ctx, s) {
    const [px, py] = this.toScreen(s.pose.t[0], s.pose.t[1]);
    const yaw = yawOf(s);
    const size = 7;
    ctx.save();
    ctx.translate(px, py);
    ctx.rotate(-yaw); // screen y points down: W's counter-clockwise is clockwise here
    ctx.beginPath();
    ctx.moveTo(size * 1.6, 0);
    ctx.lineTo(-size * 0.8, size * 0.75);
    ctx.lineTo(-size * 0.4, 0);
    ctx.lineTo(-size * 0.8, -size * 0.75);
    ctx.closePath();
    ctx.fillStyle = this.selected.has(s.id) ? '#ffffff' : classColour(classOf(s));
    ctx.strokeStyle = '#0b0d10';
    ctx.lineWidth = 1.2;
    ctx.fill();
    ctx.stroke();
    ctx.restore();
  }

  drawGrid(ctx, w, h) {
    const step = niceStep(80 / this.view.scale);
    const [x0, y1] = this.toWorld(0, 0);
    const [x1, y0] = this.toWorld(w, h);
    ctx.strokeStyle = 'rgba(255,255,255,0.07)';
    ctx.fillStyle = 'rgba(216,221,230,0.55)';
    ctx.lineWidth = 1;
    ctx.font = '10px system-ui, sans-serif';
    for (let x = Math.ceil(x0 / step) * step; x <= x1; x += step) {
      const [sx] = this.toScreen(x, 0);
      ctx.beginPath();
      ctx.moveTo(Math.round(sx) + 0.5, 0);
      ctx.lineTo(Math.round(sx) + 0.5, h);
      ctx.stroke();
      ctx.fillText(`${round(x)}`, sx + 2, h - 4);
    }
    for (let y = Math.ceil(y0 / step) * step; y <= y1; y += step) {
      const [, sy] = this.toScreen(0, y);
      ctx.beginPath();
      ctx.moveTo(0, Math.round(sy) + 0.5);
      ctx.lineTo(w, Math.round(sy) + 0.5);
      ctx.stroke();
      ctx.fillText(`${round(y)}`, 3, sy - 2);
    }
  }

  drawScale(ctx, w, h) {
    const metres = niceStep(120 / this.view.scale);
    const px = metres * this.view.scale;
    const x = w - px - 16;
    const y = h - 28;
    ctx.fillStyle = 'rgba(16,19,24,0.75)';
    ctx.fillRect(x - 6, y - 14, px + 12, 24);
    ctx.strokeStyle = '#d8dde6';
    ctx.lineWidth = 2;
    ctx.beginPath();
    ctx.moveTo(x, y);
    ctx.lineTo(x + px, y);
    ctx.stroke();
    ctx.fillStyle = '#d8dde6';
    ctx.font = '10px system-ui, sans-serif';
    ctx.fillText(`${metres} m   N ↑`, x, y - 4);
  }
}

function niceStep(raw) {
  const p = 10 ** Math.floor(Math.log10(raw));
  for (const m of [1, 2, 5, 10]) if (m * p >= raw) return m * p;
  return 10 * p;
}

function round(v) {
  return Math.abs(v) < 1e-9 ? 0 : Number(v.toFixed(6));
}
