// The operators' web viewer: wires the site map, the 3D view, the search,
// the statistics and the live updates to the atlas API.

import './viewer.css';
import { ApiError, getJson, getText, listSubmaps, storeToken, storedToken } from './api.js';
import { classCells } from './cells.js';
import { costmapCanvas, costmapCellM, pickerNames, routeSummary } from './costmap.js';
import { drawHistogram } from './chart.js';
import { hillshadeCanvas, parseEsriAscii } from './dem.js';
import { applyClassColours, classColour, classOf } from './classes.js';
import { SiteMap } from './map.js';
import { startPolling } from './poll.js';
import { siteReadout } from './site.js';
import { TerrainTiles } from './terrain.js';
import { MeshView } from './view3d.js';

// Meshes loaded at once by a box selection (the newest first): a few
// thousand triangles each, so this stays quick in a software renderer too.
const MAX_MESHES = 12;
// How often the page asks whether the atlas changed.
const POLL_MS = 3000;

const $ = (id) => document.getElementById(id);

applyClassColours(document.documentElement);

const state = {
  filters: {},
  submaps: [],
  byId: new Map(),
  rovers: new Set(),
  selected: [],
  current: null,
  signature: null,
  demEtag: null,
  needsToken: false,
  errorShown: false,
  polling: null,
  meshState: 'none', // none | loading | shown | error
  site: null, // the site anchor of /v1/atlas, with its CRS readout
  atlasSubmaps: 0, // the atlas's submaps (whatever the search shows)
  terrain: 'off', // off | loading | shown | error: the site's terrain from 3D Tiles
  terrainStale: true, // the atlas changed since the tiles were read
  terrainFramed: false,
  profile: 'default', // the rover profile the cost map and routes use
  profiles: [], // the atlas's profiles (GET /v1/profiles), by name
};

const map = new SiteMap($('map'), {
  onSelect: (ids, how) => select(ids, how),
  onReadout: (x, y) => {
    const under = map.pick(x, y)[0];
    const crs = siteReadout(state.site, x, y);
    $('map-readout').textContent =
      `x ${x.toFixed(2)} m  y ${y.toFixed(2)} m` +
      (crs ? `  ·  ${crs}` : '') +
      (under ? `  ·  #${under.id} ${under.class ? under.class.name : 'unclassified'}, ${under.rover_id}` : '');
  },
});
const view = new MeshView($('view3d'));
const terrain = new TerrainTiles(view, view.draco);

function say(text, { error = false } = {}) {
  $('message').textContent = text || '';
  $('message').classList.toggle('error', error);
  state.errorShown = error && Boolean(text);
}

function setLive(mode) {
  const live = $('live');
  live.className = `live ${mode}`;
  live.textContent = mode === 'on' ? 'live' : mode === 'off' ? 'offline' : 'live';
}

function handleError(err, what) {
  if (err instanceof ApiError && err.status === 401) {
    state.needsToken = true;
    say('This atlas needs a token: paste an operator token above and sign in.', { error: true });
  } else if (err instanceof ApiError && err.status === 403) {
    say(`${what}: this token may not read the atlas (an operator or admin token is needed).`, { error: true });
  } else {
    say(`${what}: ${err.message}`, { error: true });
  }
}

// ---- the atlas, the DEM and the submaps ------------------------------------

async function refreshSummary() {
  const atlas = await getJson('/v1/atlas');
  state.needsToken = false;
  state.site = atlas.site || null;
  state.atlasSubmaps = atlas.submaps;
  const c = atlas.class_counts;
  $('summary').textContent =
    `${atlas.submaps} submaps · flat ${c.flat} · hill ${c.hill} · obstacles ${c.obstacles} · unclassified ${atlas.unclassified}` +
    (atlas.scans_queued + atlas.scans_processing > 0
      ? ` · meshing ${atlas.scans_processing}, queued ${atlas.scans_queued}`
      : '') +
    (atlas.scans_failed ? ` · failed ${atlas.scans_failed}` : '');
  const signature = JSON.stringify([
    atlas.submaps,
    atlas.scans_done,
    atlas.class_counts,
    atlas.unclassified,
    atlas.extent,
    atlas.updated_at_ms,
  ]);
  const demSignature = atlas.dem ? `${atlas.dem.imported_at_ms}-${atlas.dem.ncols}x${atlas.dem.nrows}` : null;
  return { atlas, signature, demSignature };
}

async function refreshDem(demSignature) {
  if (demSignature === state.demEtag) return;
  state.demEtag = demSignature;
  if (!demSignature) {
    map.setDem(null, null);
    return;
  }
  const dem = parseEsriAscii(await getText('/v1/dem'));
  const { canvas } = hillshadeCanvas(dem);
  map.setDem(dem, canvas);
}

async function refreshSubmaps() {
  const list = await listSubmaps(state.filters);
  const before = state.byId;
  state.submaps = list;
  state.byId = new Map(list.map((s) => [s.id, s]));
  for (const s of list) state.rovers.add(s.rover_id);
  fillRovers();
  map.setSubmaps(list);
  document.body.dataset.footprints = String(list.length);
  // A selected submap that moved or was re-labelled is drawn again; one that
  // is gone (deleted, or outside the search) leaves the selection.
  const kept = state.selected.filter((id) => state.byId.has(id));
  const changed = kept.some((id) => !before.has(id) || before.get(id).version !== state.byId.get(id).version);
  if (kept.length !== state.selected.length || changed) {
    state.selected = kept;
    if (!kept.includes(state.current)) state.current = kept[0] ?? null;
    map.setSelection(kept);
    await showSelection({ frame: false });
  }
}

async function refreshCells() {
  const e = map.extent();
  let cells = null;
  try {
    const answer = await getJson('/v1/classification', {
      bbox: [e.x0, e.y0, e.x1, e.y1].map((v) => v.toFixed(3)).join(','),
    });
    cells = classCells(answer.cells);
  } catch (err) {
    if (!(err instanceof ApiError) || err.status !== 400) throw err;
  }
  $('l-cells-label').hidden = !cells;
  map.setCells(cells);
  map.setLayer('cells', Boolean(cells) && $('l-cells').checked);
}

// The profile picker's options, the atlas's profiles; a picked profile
// deleted meanwhile falls back to the shipped default.
async function refreshProfiles() {
  const answer = await getJson('/v1/profiles');
  state.profiles = (answer.profiles || []).map((p) => p.name);
  const names = pickerNames(state.profiles);
  const picker = $('profile');
  if ([...picker.options].map((o) => o.value).join('\n') !== names.join('\n')) {
    picker.replaceChildren(...names.map((n) => new Option(n, n)));
  }
  const fallBack = !state.profiles.includes(state.profile);
  if (fallBack) state.profile = 'default';
  picker.value = state.profile;
  return fallBack;
}

// The cost layer over the map's extent, when it is on.
async function refreshCostmap() {
  if (!$('l-cost').checked) return;
  const e = map.extent();
  const answer = await getJson('/v1/costmap', {
    bbox: [e.x0, e.y0, e.x1, e.y1].map((v) => v.toFixed(3)).join(','),
    cell_m: costmapCellM(e).toFixed(1),
    profile: state.profile,
  });
  const canvas = costmapCanvas(answer);
  map.setCostmap(
    canvas && {
      canvas,
      profile: answer.profile?.name,
      x0: answer.x0_m,
      y0: answer.y0_m,
      x1: answer.x0_m + answer.cols * answer.cell_m,
      y1: answer.y0_m + answer.rows * answer.cell_m,
    },
  );
}

// ---- routes: two clicks on the map -----------------------------------------

const routing = { on: false, from: null };

function showRoute(text, { error = false } = {}) {
  $('route-info').hidden = !text;
  $('route-info').textContent = text || '';
  $('route-info').classList.toggle('error', error);
}

async function routePoint(x, y) {
  if (!routing.from) {
    routing.from = [x, y];
    map.setRoute({ points: [], ends: [routing.from] });
    showRoute(`from ${x.toFixed(2)}, ${y.toFixed(2)}: click where to go`);
    return;
  }
  const from = routing.from;
  routing.from = null;
  map.setRoute({ points: [], ends: [from, [x, y]] });
  showRoute('planning…');
  try {
    const route = await getJson('/v1/route', {
      from: from.map((v) => v.toFixed(3)).join(','),
      to: [x, y].map((v) => v.toFixed(3)).join(','),
      profile: state.profile,
    });
    map.setRoute({ points: route.geometry.coordinates, ends: [from, [x, y]], profile: route.properties?.profile });
    showRoute(routeSummary(route.properties));
  } catch (err) {
    if (err instanceof ApiError && (err.status === 422 || err.status === 503)) {
      showRoute(`no route: ${err.problem?.detail ?? err.message}`, { error: true });
    } else {
      handleError(err, 'route');
      showRoute('');
    }
  }
}

function setRouting(on) {
  routing.on = on;
  routing.from = null;
  map.onPoint = on ? routePoint : null;
  $('route-mode').classList.toggle('active', on);
  $('route-mode').textContent = on ? 'stop routing' : 'plan a route';
  if (on) showRoute('click the start on the map');
  else {
    showRoute('');
    map.setRoute(null);
  }
}

// The summary, then the DEM, submaps and class map where they changed (all
// of them when `force`).
async function refresh({ force }) {
  try {
    const { signature, demSignature } = await refreshSummary();
    await refreshDem(demSignature);
    if (force || signature !== state.signature) {
      await refreshSubmaps();
      await refreshCells();
      await refreshProfiles();
      await refreshCostmap();
      state.signature = signature;
      state.terrainStale = true;
      await showTerrain();
    }
    setLive('on');
    if (state.errorShown) say('');
  } catch (err) {
    setLive('off');
    handleError(err, force ? 'loading the atlas' : 'live update');
  }
}

const refreshAll = () => refresh({ force: true });

// Live: a cheap summary every few seconds; the submaps are fetched again
// only when it changed (a scan was meshed; a submap deleted, re-posed or
// re-labelled: the summary's updated_at moves).
async function poll() {
  if (state.needsToken) return; // until someone signs in
  await refresh({ force: false });
}

// The next poll is scheduled when the previous one has finished (poll.js),
// so a slow atlas is never asked twice at once.
function startLive() {
  if (state.polling) state.polling.stop();
  state.polling = startPolling(async () => {
    if (!document.hidden) await poll();
  }, POLL_MS);
}

// ---- selection, 3D view and statistics ------------------------------------

async function select(ids, { additive = false, box = false } = {}) {
  let chosen = ids;
  if (additive) {
    const set = new Set(state.selected);
    for (const id of ids) {
      if (set.has(id) && !box) set.delete(id);
      else set.add(id);
    }
    chosen = [...set];
  }
  let note = '';
  if (chosen.length > MAX_MESHES) {
    note = `${chosen.length} submaps in the box: showing the ${MAX_MESHES} newest.`;
    chosen = [...chosen].sort((a, b) => b - a).slice(0, MAX_MESHES);
  }
  state.selected = chosen;
  state.current = chosen.includes(state.current) ? state.current : (chosen[0] ?? null);
  map.setSelection(chosen);
  say(note);
  await showSelection({ frame: true });
}

function setTerrainState(mode) {
  state.terrain = mode;
  document.body.dataset.terrain = mode;
}

// The site's terrain (terrain.js) is drawn while no submap is selected and
// its box is ticked; the tiles are read again when the atlas changed.
async function showTerrain() {
  const wanted = $('terrain').checked && state.selected.length === 0 && state.atlasSubmaps > 0;
  view.content.visible = !wanted;
  if (!wanted) {
    terrain.setVisible(false);
    if (state.terrain !== 'off') setTerrainState('off');
    return;
  }
  $('view-empty').hidden = true;
  terrain.setVisible(true);
  if (terrain.active && !state.terrainStale) {
    setTerrainState('shown');
    return;
  }
  if (state.terrain === 'loading') return; // the next refresh reads them again
  state.terrainStale = false;
  setTerrainState('loading');
  try {
    const box = await terrain.start();
    if (!state.terrainFramed) {
      view.frameBox(box);
      state.terrainFramed = true;
    }
    setTerrainState('shown');
  } catch (err) {
    setTerrainState('error');
    handleError(err, 'loading the terrain tiles');
  }
}

async function showSelection({ frame }) {
  const submaps = state.selected.map((id) => state.byId.get(id)).filter(Boolean);
  renderChips();
  renderDetails();
  $('view-empty').hidden = submaps.length > 0;
  $('view-title').textContent = submaps.length
    ? `3D view · ${submaps.length} submap${submaps.length > 1 ? 's' : ''}`
    : '3D view';
  state.meshState = submaps.length ? 'loading' : 'none';
  document.body.dataset.meshState = state.meshState;
  try {
    await showTerrain();
    const drawn = await view.show(submaps, { frame });
    if (!drawn) return; // a newer selection took over
    view.highlight(state.current);
    state.meshState = submaps.length ? 'shown' : 'none';
  } catch (err) {
    state.meshState = 'error';
    handleError(err, 'loading meshes');
  }
  document.body.dataset.meshState = state.meshState;
}

function renderChips() {
  const list = $('selection-list');
  list.replaceChildren();
  for (const id of state.selected) {
    const s = state.byId.get(id);
    if (!s) continue;
    const chip = document.createElement('span');
    chip.className = `chip${id === state.current ? ' current' : ''}`;
    const dot = document.createElement('span');
    dot.className = 'dot';
    dot.style.background = classColour(classOf(s));
    chip.append(dot, `#${s.id}`);
    chip.title = `${s.rover_id} · ${s.captured_at}`;
    chip.addEventListener('click', () => {
      state.current = id;
      renderChips();
      renderDetails();
      view.highlight(id);
    });
    list.append(chip);
  }
}

const fmt = (v, digits = 2, unit = '') => (Number.isFinite(v) ? `${v.toFixed(digits)}${unit}` : '–');

function renderDetails() {
  const table = $('stats');
  table.replaceChildren();
  const s = state.byId.get(state.current);
  if (!s) {
    drawHistogram($('histogram'), null, null);
    return;
  }
  const st = s.statistics;
  const cls = s.class ? `${s.class.name} (${Math.round(100 * s.class.probability[s.class.name])} %)` : 'unclassified';
  const rows = [
    ['submap', `#${s.id} · v${s.version}`],
    ['rover', s.rover_id],
    ['captured', s.captured_at.replace('T', ' ').replace(/\.\d+Z$/, 'Z')],
    ['class', cls],
    ['position (m)', s.pose.t.map((v) => v.toFixed(2)).join(', ')],
    ['vertices', `${s.counts.vertices_full} → ${s.counts.vertices}`],
    ['triangles', `${s.counts.triangles_full} → ${s.counts.triangles}`],
    [
      'decimation',
      `${fmt(100 * s.decimation.achieved_ratio, 1, ' %')} of ${fmt(100 * s.decimation.target_ratio, 0, ' %')}`,
    ],
    [
      'max error',
      `${fmt(1000 * s.decimation.measured_error_m, 2, ' mm')} ≤ ${fmt(1000 * s.decimation.max_error_m, 1, ' mm')}`,
    ],
    ['effective range', fmt(st.effective_range_m, 1, ' m')],
    ['area 3D / projected', `${fmt(st.total_area_m2, 1)} / ${fmt(st.projected_area_m2, 1, ' m²')}`],
    ['coverage', `${fmt(st.coverage_pct, 1, ' %')} (${fmt(st.coverage_max_range_pct, 1, ' %')} at 50 m)`],
    ['perimeter', fmt(st.perimeter_m, 1, ' m')],
    ['relief / max elev.', `${fmt(st.relief_m, 2)} / ${fmt(st.max_elevation_m, 2, ' m')}`],
    ['slope (area-wt.)', `${fmt(st.mean_slope_area_deg, 1)} ± ${fmt(st.slope_std_area_deg, 1, '°')}`],
    ['slope (per triangle)', `${fmt(st.mean_slope_deg, 1)} ± ${fmt(st.slope_std_deg, 1, '°')}`],
    ['mesh', `${(s.mesh.mesh_bytes / 1024).toFixed(1)} KiB Draco, ${s.mesh.position_bits} bits`],
  ];
  for (const [k, v] of rows) {
    const tr = document.createElement('tr');
    const th = document.createElement('th');
    th.textContent = k;
    const td = document.createElement('td');
    td.textContent = v;
    tr.append(th, td);
    table.append(tr);
  }
  drawHistogram($('histogram'), st.slope_histogram, st.slope_histogram_full);
}

// ---- search and login --------------------------------------------------------

function fillRovers() {
  const select = $('q-rover');
  const current = select.value;
  const have = new Set([...select.options].map((o) => o.value));
  for (const r of [...state.rovers].sort()) {
    if (have.has(r)) continue;
    const o = document.createElement('option');
    o.value = r;
    o.textContent = r;
    select.append(o);
  }
  select.value = current;
}

// A datetime-local value read as UTC (rover operations keep UTC), RFC 3339.
function utc(value) {
  if (!value) return undefined;
  return `${value.length === 16 ? `${value}:00` : value}Z`;
}

$('search').addEventListener('submit', async (e) => {
  e.preventDefault();
  state.filters = {
    class: $('q-class').value || undefined,
    rover_id: $('q-rover').value || undefined,
    from: utc($('q-from').value),
    to: utc($('q-to').value),
  };
  try {
    await refreshSubmaps();
    say(`${state.submaps.length} submaps match.`);
  } catch (err) {
    handleError(err, 'search');
  }
});

$('q-clear').addEventListener('click', async () => {
  for (const id of ['q-class', 'q-rover', 'q-from', 'q-to']) $(id).value = '';
  state.filters = {};
  try {
    await refreshSubmaps();
    say('');
  } catch (err) {
    handleError(err, 'search');
  }
});

for (const name of ['hillshade', 'footprints', 'poses', 'cells']) {
  $(`l-${name}`).addEventListener('change', (e) => map.setLayer(name, e.target.checked));
}

$('terrain').addEventListener('change', () => showTerrain());
$('l-cost').addEventListener('change', async (e) => {
  map.setLayer('cost', e.target.checked);
  try {
    await refreshCostmap();
  } catch (err) {
    handleError(err, 'cost map');
  }
});
// A route planned for another profile no longer answers for this one.
$('profile').addEventListener('change', async (e) => {
  state.profile = e.target.value;
  if (routing.on) setRouting(true);
  try {
    await refreshCostmap();
  } catch (err) {
    handleError(err, 'cost map');
  }
});
// Profiles made since the page loaded show when the picker is opened.
$('profile').addEventListener('focus', async () => {
  try {
    if (await refreshProfiles()) {
      if (routing.on) setRouting(true);
      await refreshCostmap();
    }
  } catch (err) {
    handleError(err, 'profiles');
  }
});
$('route-mode').addEventListener('click', () => setRouting(!routing.on));

$('colour-mode').addEventListener('change', (e) => {
  view.setColourMode(e.target.value);
  terrain.setColourMode(e.target.value);
  $('slope-legend').hidden = e.target.value !== 'slope';
});

function showLogin() {
  const signedIn = Boolean(storedToken());
  $('token').value = '';
  $('token').placeholder = signedIn ? 'signed in (token kept for this tab)' : 'operator token (empty: anonymous)';
  $('sign-out').hidden = !signedIn;
}

$('login').addEventListener('submit', async (e) => {
  e.preventDefault();
  const token = $('token').value.trim();
  if (token) storeToken(token);
  showLogin();
  state.demEtag = null;
  await refreshAll();
});

$('sign-out').addEventListener('click', async () => {
  storeToken('');
  showLogin();
  await refreshAll();
});

// ---- start ---------------------------------------------------------------------

// For the end-to-end test (tests/web/viewer_test.mjs) and a curious operator's console.
window.atlasViewer = { state, map, view, terrain, select };

showLogin();
refreshAll().then(() => {
  document.body.dataset.ready = 'true';
  startLive();
});
