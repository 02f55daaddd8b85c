// REST client for /api/v1: JSON in and out, problem+json errors thrown as ApiError (status,
// title, detail, errors [{pointer, detail}]). The bearer token is kept in localStorage.
const BASE = '/api/v1';
const TOKEN_KEY = 'agv-station.token';

export class ApiError extends Error {
  constructor(status, problem) {
    super(problem.detail || problem.title || `HTTP ${status}`);
    this.status = status;
    this.problem = problem;
    this.errors = Array.isArray(problem.errors) ? problem.errors : [];
  }
}

export const token = {
  get: () => localStorage.getItem(TOKEN_KEY) || '',
  set: (t) => (t ? localStorage.setItem(TOKEN_KEY, t) : localStorage.removeItem(TOKEN_KEY)),
};

// The token goes with every request but the GETs (reading needs none), and with `withToken` GETs
// (GET /whoami, which names the token's holder and role).
export async function api(method, path, body, { headers = {}, withToken = false } = {}) {
  const h = { Accept: 'application/json', ...headers };
  if (body !== undefined) h['Content-Type'] = 'application/json';
  if ((method !== 'GET' || withToken) && token.get()) h.Authorization = `Bearer ${token.get()}`;
  const res = await fetch(BASE + path, { method, headers: h, body: body === undefined ? undefined : JSON.stringify(body) });
  if (res.status === 204) return null;
  const type = res.headers.get('Content-Type') || '';
  const data = type.includes('json') ? await res.json() : await res.text();
  if (!res.ok) throw new ApiError(res.status, typeof data === 'object' ? data : { detail: String(data) });
  return data;
}

export const get = (p) => api('GET', p);
export const post = (p, b, o) => api('POST', p, b, o);

// Who the stored token acts as: {name, role} ('none' without a token, 'refused' for a wrong or
// revoked one).
export async function whoami() {
  if (!token.get()) return { name: null, role: 'none' };
  try {
    const w = await api('GET', '/whoami', undefined, { withToken: true });
    return { name: w.name, role: w.role };
  } catch (e) {
    if (e instanceof ApiError && e.status === 401) return { name: null, role: 'refused' };
    throw e;
  }
}
