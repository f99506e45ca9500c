// Number, date and duration formatting shared by the pages.

export function number(value, digits = 3) {
  if (value === null || value === undefined || Number.isNaN(value)) return "–";
  if (typeof value !== "number") return String(value);
  if (value !== 0 && (Math.abs(value) < 1e-3 || Math.abs(value) >= 1e6)) return value.toExponential(digits - 1);
  return Number(value.toPrecision(digits)).toString();
}

export function fixed(value, decimals) {
  if (value === null || value === undefined || Number.isNaN(value)) return "–";
  return Number(value).toFixed(decimals);
}

export function duration(seconds) {
  if (seconds === null || seconds === undefined || !Number.isFinite(seconds)) return "–";
  if (seconds < 60) return `${Math.round(seconds)} s`;
  if (seconds < 3600) return `${Math.floor(seconds / 60)} min ${Math.round(seconds % 60)} s`;
  return `${Math.floor(seconds / 3600)} h ${Math.round((seconds % 3600) / 60)} min`;
}

export function date(iso) {
  if (!iso) return "–";
  const value = new Date(iso);
  if (Number.isNaN(value.getTime())) return iso;
  return value.toLocaleString(undefined, { year: "numeric", month: "short", day: "2-digit",
                                           hour: "2-digit", minute: "2-digit" });
}

// A run's specimen size (RunBrief's width_mm and height_mm).
export function size(run) {
  return run && run.width_mm != null ? `${number(run.width_mm)} × ${number(run.height_mm)} mm` : "–";
}

// A tiny element builder: el("td", {class: "x", text: "y"}, child, ...).
export function el(tag, attributes = {}, ...children) {
  const node = document.createElement(tag);
  for (const [key, value] of Object.entries(attributes)) {
    if (value === undefined || value === null || value === false) continue;
    if (key === "text") node.textContent = value;
    else if (key === "class") node.className = value;
    else if (key === "dataset") Object.assign(node.dataset, value);
    else if (key.startsWith("on")) node.addEventListener(key.slice(2), value);
    else if (value === true) node.setAttribute(key, "");
    else node.setAttribute(key, value);
  }
  for (const child of children.flat()) {
    if (child === null || child === undefined || child === false) continue;
    node.append(child instanceof Node ? child : document.createTextNode(String(child)));
  }
  return node;
}

export function errorText(error) {
  if (!error) return "";
  if (Array.isArray(error.detail)) return error.detail.map((d) => d.msg).join("; ");
  return error.message || String(error);
}

// A run's tags as nodes: text, except a study's tag (study:<id>, set by POST /api/studies),
// which links to the study's page.
export function tagNodes(tags) {
  return tags.flatMap((tag, i) => {
    const node = tag.startsWith("study:")
      ? el("a", { href: `#/study/${encodeURIComponent(tag.slice("study:".length))}`, class: "study-tag", text: tag })
      : tag;
    return i ? [", ", node] : [node];
  });
}
