// The REST API of the backend (/api, see /docs). Every call returns parsed JSON or
// throws an ApiError carrying the HTTP status and the server's `detail`.

export class ApiError extends Error {
  constructor(status, detail, url) {
    super(typeof detail === "string" ? detail : `HTTP ${status} from ${url}`);
    this.status = status;
    this.detail = detail; // a string, or FastAPI's list of {loc, msg, type} for a 422
    this.url = url;
  }
}

// The access token, once the server has asked for one: kept for this browser session
// (sessionStorage: gone when the tab closes), sent with every call.
const TOKEN_KEY = "mesocrete.token";

export function accessToken() {
  return sessionStorage.getItem(TOKEN_KEY);
}

export function forgetToken() {
  sessionStorage.removeItem(TOKEN_KEY);
}

function askForToken(detail) {
  const entered = window.prompt(
    `${detail}\n\nThis server needs an access token (ask its admin, who makes one with ` +
    "`mesocrete token create`). Paste yours:", "");
  if (!entered || !entered.trim()) return false;
  sessionStorage.setItem(TOKEN_KEY, entered.trim());
  return true;
}

async function request(url, options = {}, retried = false) {
  const headers = { Accept: "application/json", ...(options.headers || {}) };
  const token = accessToken();
  if (token) headers.Authorization = `Bearer ${token}`;
  let response;
  try {
    response = await fetch(url, { ...options, headers });
  } catch (error) {
    throw new ApiError(0, `The server cannot be reached (${error.message})`, url);
  }
  if (response.status === 401 && !retried) {
    const detail = await response.text().then((t) => {
      try { return JSON.parse(t).detail; } catch { return t; }
    });
    forgetToken();
    if (askForToken(detail)) return request(url, options, true);
    throw new ApiError(401, detail, url);
  }
  const text = await response.text();
  let body = null;
  if (text) {
    try { body = JSON.parse(text); } catch { body = text; }
  }
  if (!response.ok) {
    const detail = body && typeof body === "object" && "detail" in body ? body.detail : body;
    throw new ApiError(response.status, detail || response.statusText, url);
  }
  return body;
}

function query(params) {
  const search = new URLSearchParams();
  for (const [key, value] of Object.entries(params)) {
    if (value === undefined || value === null || value === "") continue;
    if (Array.isArray(value)) value.forEach((v) => search.append(key, v));
    else search.append(key, value);
  }
  const text = search.toString();
  return text ? `?${text}` : "";
}

function postJson(url, body) {
  return request(url, {
    method: "POST",
    headers: { "Content-Type": "application/json", Accept: "application/json" },
    body: JSON.stringify(body),
  });
}

export const api = {
  openapi: () => request("/openapi.json"),
  health: () => request("/api/health"),
  presets: () => request("/api/presets"),
  preset: (name) => request(`/api/presets/${encodeURIComponent(name)}`),
  submit: (body) => postJson("/api/simulations", body),
  runs: (params = {}) => request(`/api/simulations${query(params)}`),
  run: (id) => request(`/api/simulations/${encodeURIComponent(id)}`),
  cancel: (id) => request(`/api/simulations/${encodeURIComponent(id)}/cancel`, { method: "POST" }),
  mesh: (id) => request(`/api/simulations/${encodeURIComponent(id)}/mesh`),
  curve: (id) => request(`/api/simulations/${encodeURIComponent(id)}/curve`),
  frames: (id) => request(`/api/simulations/${encodeURIComponent(id)}/frames`),
  frame: (id, index) => request(`/api/simulations/${encodeURIComponent(id)}/frames/${index}`),
  submitStudy: (body) => postJson("/api/studies", body),
  studies: (params = {}) => request(`/api/studies${query(params)}`),
  study: (id) => request(`/api/studies/${encodeURIComponent(id)}`),
  exportUrl: (id, params) => `/api/simulations/${encodeURIComponent(id)}/export${query(params)}`,
};
