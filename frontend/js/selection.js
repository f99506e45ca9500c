// The runs chosen for comparison, kept for the browser tab (sessionStorage).
const KEY = "mesocrete.compare";

export function selected() {
  try { return JSON.parse(sessionStorage.getItem(KEY) || "[]"); } catch { return []; }
}

export function setSelected(ids) { sessionStorage.setItem(KEY, JSON.stringify([...new Set(ids)])); }

export function toggle(id, on) {
  const ids = selected().filter((x) => x !== id);
  if (on) ids.push(id);
  setSelected(ids);
  return ids;
}
