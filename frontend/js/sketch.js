// The live geometry sketch of the New-simulation page: specimen outline, loading plates
// and the largest aggregate, all to scale (one SVG user unit = 1 mm).

import { number } from "./format.js";

const SVG = "http://www.w3.org/2000/svg";
// As drawn by mesocrete.io.mesh_json.plates: plate height 0.06·H, overhang 0.1·W.
const PLATE_HEIGHT = 0.06;
const PLATE_OVERHANG = 0.1;

function svg(tag, attributes = {}, text) {
  const node = document.createElementNS(SVG, tag);
  for (const [k, v] of Object.entries(attributes)) node.setAttribute(k, v);
  if (text !== undefined) node.textContent = text;
  return node;
}

export function drawSketch(target, spec) {
  const g = spec.geometry || {};
  const width = Number(g.width_mm), height = Number(g.height_mm);
  target.replaceChildren();
  if (!(width > 0 && height > 0) || !Number.isFinite(width + height)) {
    const empty = svg("svg", { viewBox: "0 0 100 40", role: "img", "aria-label": "No sketch: width and height must be positive" });
    empty.append(svg("text", { x: 50, y: 20, "font-size": 5, "text-anchor": "middle", class: "sketch-label" }, "Enter a positive width and height"));
    target.append(empty);
    return { valid: false };
  }
  const plate = PLATE_HEIGHT * height, overhang = PLATE_OVERHANG * width;
  const margin = 0.12 * Math.max(width, height);
  const font = 0.045 * Math.max(width, height);
  const x0 = -overhang - margin, y0 = -plate - margin;
  const w = width + 2 * (overhang + margin) + 6 * font, h = height + 2 * (plate + margin);
  const aggregates = spec.aggregates || {};
  const grading = Array.isArray(aggregates.grading) ? aggregates.grading : [];
  const largest = aggregates.enabled ? Math.max(0, ...grading.map((c) => Number(c.diameter_mm) || 0)) : 0;
  const cell = g.n_cells ? Math.sqrt((width * height) / Number(g.n_cells)) : Number(g.cell_size_mm);
  const tooLarge = largest > Math.min(width, height);

  // y grows downwards in SVG: flip so the specimen sits with y = 0 at the bottom plate.
  const root = svg("svg", {
    viewBox: `${x0} ${-(y0 + h)} ${w} ${h}`, role: "img", class: "sketch-svg",
    "aria-label": `Specimen ${number(width)} × ${number(height)} mm` +
      (largest ? `, largest aggregate ${number(largest)} mm` : ", no aggregates"),
  });
  const flip = svg("g", { transform: "scale(1,-1)" });
  flip.append(
    svg("rect", { x: -overhang, y: -plate, width: width + 2 * overhang, height: plate, class: "sketch-plate", "data-part": "plate-bottom" }),
    svg("rect", { x: -overhang, y: height, width: width + 2 * overhang, height: plate, class: "sketch-plate", "data-part": "plate-top" }),
    svg("rect", { x: 0, y: 0, width, height, class: "sketch-specimen", "data-part": "specimen",
                  "stroke-width": 0.006 * Math.max(width, height) }),
  );
  if (largest > 0) {
    flip.append(svg("circle", { cx: width / 2, cy: height / 2, r: largest / 2,
      class: tooLarge ? "sketch-aggregate too-large" : "sketch-aggregate", "data-part": "aggregate" }));
  }
  if (cell > 0 && cell < Math.min(width, height)) {
    flip.append(svg("rect", { x: 0.04 * width, y: 0.04 * height, width: cell, height: cell, class: "sketch-cell", "data-part": "cell" }));
  }
  // Loading arrow on the top plate.
  const ax = width / 2, top = height + plate;
  flip.append(svg("path", { d: `M ${ax} ${top + margin * 0.8} L ${ax} ${top + margin * 0.15}`, class: "sketch-arrow",
                            "stroke-width": font * 0.15 }));
  flip.append(svg("path", { d: `M ${ax - font * 0.4} ${top + margin * 0.35} L ${ax} ${top + margin * 0.12} L ${ax + font * 0.4} ${top + margin * 0.35} Z`,
                            class: "sketch-arrowhead" }));
  root.append(flip);
  // Dimension labels (unflipped text).
  root.append(
    svg("text", { x: width / 2, y: plate + margin * 0.55, "font-size": font, "text-anchor": "middle", class: "sketch-label" }, `D = ${number(width)} mm`),
    svg("text", { x: width + overhang + margin * 0.1, y: -height / 2, "font-size": font, class: "sketch-label" }, `H = ${number(height)} mm`),
  );
  if (largest > 0) {
    root.append(svg("text", { x: width / 2, y: -height / 2 + largest / 2 + font * 1.2, "font-size": font * 0.85,
                              "text-anchor": "middle", class: "sketch-label" }, `Ø ${number(largest)} mm`));
  }
  target.append(root);
  const cells = cell > 0 ? Math.round((width * height) / (cell * cell)) : null;
  return { valid: true, largest, tooLarge, cells, cell };
}
