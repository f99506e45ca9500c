// The crack-opening colour bar (mm): one swatch per crack class of the mesh canvas.
import { CRACK_COLORS, CRACK_WIDTHS_PX } from "./mesh_canvas.js";
import { el, number } from "./format.js";

export function renderColorbar(target, bounds, top) {
  const items = bounds.map((low, k) => {
    const high = k + 1 < bounds.length ? bounds[k + 1] : null;
    const text = high === null ? `≥ ${number(low, 2)}` : `${number(low, 2)}–${number(high, 2)}`;
    return el("li", {},
      el("span", { class: "swatch", style: `background:${CRACK_COLORS[k]};height:${Math.max(4, CRACK_WIDTHS_PX[k] * 3)}px` }),
      el("span", { class: "swatch-label", text }));
  });
  target.replaceChildren(
    el("span", { class: "colorbar-title", text: "Crack opening (mm)" }),
    el("ol", { class: "colorbar-items", "aria-label": `Crack opening classes in mm, from ${number(bounds[0], 2)} to ${number(top, 2)} and above` }, items));
}
