// The atlas API as the page uses it: the same public routes as any client
// (api/openapi.json), with the operator's bearer token when one is given.
// The token lives in sessionStorage (gone with the tab) and only ever in the
// Authorization header: atlasd refuses a token in a URL.

const TOKEN_KEY = 'terrain-atlas.token';

export class ApiError extends Error {
  constructor(status, problem, path) {
    const detail = problem && problem.detail ? problem.detail : `HTTP ${status}`;
    super(`${path}: ${detail}`);
    this.status = status;
    this.problem = problem;
  }
}

export function storedToken() {
  try {
    return sessionStorage.getItem(TOKEN_KEY) || '';
  } catch {
    return '';
  }
}

export function storeToken(token) {
  if (token) sessionStorage.setItem(TOKEN_KEY, token);
  else sessionStorage.removeItem(TOKEN_KEY);
}

function query(params) {
  const q = new URLSearchParams();
  for (const [k, v] of Object.entries(params || {})) {
    if (v !== undefined && v !== null && v !== '') q.set(k, String(v));
  }
  const s = q.toString();
  return s ? `?${s}` : '';
}

async function request(path, params, accept) {
  const headers = { Accept: accept };
  const token = storedToken();
  if (token) headers.Authorization = `Bearer ${token}`;
  const url = path + query(params);
  const response = await fetch(url, { headers, cache: 'no-cache' });
  if (!response.ok) {
    let problem = null;
    try {
      problem = await response.json();
    } catch {
      // not problem+json: the status says enough
    }
    throw new ApiError(response.status, problem, path);
  }
  return response;
}

export async function getJson(path, params) {
  return (await request(path, params, 'application/json')).json();
}

export async function getText(path, params) {
  return (await request(path, params, 'text/plain')).text();
}

export async function getBytes(path, params) {
  return (await request(path, params, 'model/gltf-binary, application/octet-stream')).arrayBuffer();
}

// Every submap matching `filters` ({class, rover_id, from, to, bbox}), following
// next_cursor; at most `max`.
export async function listSubmaps(filters, max = 20000) {
  const out = [];
  let cursor = null;
  do {
    const page = await getJson('/v1/submaps', { ...filters, limit: 1000, cursor });
    out.push(...page.submaps);
    cursor = page.next_cursor;
  } while (cursor && out.length < max);
  return out;
}
