// The live geometry sketch of the New-simulation page: the test's specimen outline (a
// rectangle, the splitting test's disc, the bending test's notched beam), its plates,
// supports or strips, the load, and the largest aggregate, all to scale (one SVG user
// unit = 1 mm).

import { number } from "./format.js";
import { testGeometry, testOf } from "./lab_tests.js";

const SVG = "http://www.w3.org/2000/svg";
// As drawn by mesocrete.mechanics.setups.plate_drawings: plate thickness 0.06 × the
// smaller side, a full plate overhangs the specimen by 0.1 × the width.
const PLATE_THICKNESS = 0.06;
const PLATE_OVERHANG = 0.1;

function svg(tag, attributes = {}, text) {
  const node = document.createElementNS(SVG, tag);
  for (const [k, v] of Object.entries(attributes)) node.setAttribute(k, v);
  if (text !== undefined) node.textContent = text;
  return node;
}

// A load arrow pointing at (x, y) from direction (dx, dy) (unit vector, world y up).
function arrow(x, y, dx, dy, length, font) {
  const tail = [x - dx * length, y - dy * length];
  const head = 0.4 * font, back = 0.55 * font;
  const bx = x - dx * back, by = y - dy * back;
  return [
    svg("path", { d: `M ${tail[0]} ${tail[1]} L ${bx} ${by}`, class: "sketch-arrow", "stroke-width": font * 0.15 }),
    svg("path", { d: `M ${bx - dy * head} ${by + dx * head} L ${x} ${y} L ${bx + dy * head} ${by - dx * head} Z`,
                  class: "sketch-arrowhead" }),
  ];
}

// Plates as rectangles [part, x, y, width, height, role] and arrows per test.
function layout(test, geometry, thickness) {
  const { width, height } = geometry;
  const full = (y, part, role) => [part, -PLATE_OVERHANG * width, y, width * (1 + 2 * PLATE_OVERHANG), thickness, role];
  if (test === "splitting") {
    const b = geometry.bearing;
    return { plates: [["strip-bottom", width / 2 - b / 2, -thickness, b, thickness, "fixed"],
                      ["strip-top", width / 2 - b / 2, height, b, thickness, "driven"]],
             arrows: [[width / 2, height + thickness, 0, -1]] };
  }
  if (test === "bending") {
    const b = geometry.bearing, left = width / 2 - geometry.span / 2, right = width / 2 + geometry.span / 2;
    return { plates: [["support-pin", left - b / 2, -thickness, b, thickness, "fixed"],
                      ["support-roller", right - b / 2, -thickness, b, thickness, "fixed"],
                      ["loading-head", width / 2 - b / 2, height, b, thickness, "driven"]],
             arrows: [[width / 2, height + thickness, 0, -1]] };
  }
  const plates = [full(-thickness, "plate-bottom", "fixed"), full(height, "plate-top", "driven")];
  if (test === "tension") return { plates, arrows: [[width / 2, height + thickness, 0, 1]] };
  if (test === "biaxial") {
    plates.push(["plate-left", -thickness, 0, thickness, height, "fixed"],
                ["plate-right", width, 0, thickness, height, "servo"]);
    return { plates, arrows: [[width / 2, height + thickness, 0, -1], [width + thickness, height / 2, -1, 0]] };
  }
  return { plates, arrows: [[width / 2, height + thickness, 0, -1]] };
}

export function drawSketch(target, spec) {
  const test = testOf(spec);
  const geometry = testGeometry(test, spec.geometry || {});
  const { width, height } = geometry;
  target.replaceChildren();
  if (!(width > 0 && height > 0) || !Number.isFinite(width + height)) {
    const empty = svg("svg", { viewBox: "0 0 100 40", role: "img", "aria-label": "No sketch: width and height must be positive" });
    empty.append(svg("text", { x: 50, y: 20, "font-size": 5, "text-anchor": "middle", class: "sketch-label" }, "Enter a positive width and height"));
    target.append(empty);
    return { valid: false };
  }
  const size = Math.max(width, height);
  const thickness = PLATE_THICKNESS * Math.min(width, height);
  const overhang = PLATE_OVERHANG * width;
  const margin = 0.12 * size;
  const font = 0.045 * size;
  const x0 = -overhang - margin, y0 = -thickness - margin;
  const w = width + 2 * (overhang + margin) + 6 * font, h = height + 2 * (thickness + margin);
  const aggregates = spec.aggregates || {};
  const grading = Array.isArray(aggregates.grading) ? aggregates.grading : [];
  const largest = aggregates.enabled ? Math.max(0, ...grading.map((c) => Number(c.diameter_mm) || 0)) : 0;
  // The mean cell size comes from the width × height rectangle (Geometry.mean_cell_size_mm);
  // the disc's cells fill π/4 of it.
  const area = test === "splitting" ? (Math.PI / 4) * width * width : width * height;
  const cell = spec.geometry && spec.geometry.n_cells ? Math.sqrt((width * height) / Number(spec.geometry.n_cells)) : Number((spec.geometry || {}).cell_size_mm);
  const tooLarge = largest > Math.min(width, height);
  const { plates, arrows } = layout(test, geometry, thickness);

  // y grows downwards in SVG: flip so the specimen sits with y = 0 at the bottom.
  const describe = test === "splitting" ? `Disc of diameter ${number(width)} mm between two bearing strips`
    : test === "bending" ? `Beam ${number(width)} × ${number(height)} mm, span ${number(geometry.span)} mm, notch ${number(geometry.notch)} mm deep`
    : `Specimen ${number(width)} × ${number(height)} mm`;
  const root = svg("svg", {
    viewBox: `${x0} ${-(y0 + h)} ${w} ${h}`, role: "img", class: "sketch-svg", "data-test": test,
    "aria-label": describe + (largest ? `, largest aggregate ${number(largest)} mm` : ", no aggregates"),
  });
  const flip = svg("g", { transform: "scale(1,-1)" });
  const stroke = 0.006 * size;
  for (const [part, x, y, pw, ph, role] of plates) {
    flip.append(svg("rect", { x, y, width: pw, height: ph, class: `sketch-plate role-${role}`, "data-part": part, "data-role": role }));
  }
  if (test === "splitting") {
    flip.append(svg("circle", { cx: width / 2, cy: height / 2, r: width / 2, class: "sketch-specimen", "data-part": "specimen",
                                "stroke-width": stroke }));
  } else {
    flip.append(svg("rect", { x: 0, y: 0, width, height, class: "sketch-specimen", "data-part": "specimen", "stroke-width": stroke }));
  }
  if (test === "bending" && geometry.notch > 0) {
    flip.append(svg("path", { d: `M ${width / 2} 0 L ${width / 2} ${geometry.notch}`, class: "sketch-notch", "data-part": "notch",
                              "stroke-width": Math.max(stroke * 1.5, 0.004 * size) }));
  }
  if (largest > 0) {
    flip.append(svg("circle", { cx: width / 2, cy: height / 2, r: largest / 2,
      class: tooLarge ? "sketch-aggregate too-large" : "sketch-aggregate", "data-part": "aggregate" }));
  }
  if (cell > 0 && cell < Math.min(width, height)) {
    const at = test === "splitting" ? [width / 2 - cell / 2, 0.25 * height] : [0.04 * width, 0.04 * height];
    flip.append(svg("rect", { x: at[0], y: at[1], width: cell, height: cell, class: "sketch-cell", "data-part": "cell" }));
  }
  // Push arrows end on the plate; the tension test's pull starts there.
  const length = margin * 0.65;
  for (const [x, y, dx, dy] of arrows) {
    const tip = test === "tension" ? [x + dx * length, y + dy * length] : [x, y];
    flip.append(...arrow(tip[0], tip[1], dx, dy, length, font));
  }
  root.append(flip);
  // Dimension labels (unflipped text).
  const labels = test === "splitting"
    ? [[`D = ${number(width)} mm`, width / 2, thickness + margin * 0.55, "middle"],
       [`strips ${number(geometry.bearing)} mm`, width + overhang * 0.2, -height * 0.9, "start"]]
    : test === "bending"
      ? [[`L = ${number(width)} mm, S = ${number(geometry.span)} mm`, width / 2, thickness + margin * 0.55, "middle"],
         [`d = ${number(height)} mm`, width + overhang + margin * 0.1, -height / 2, "start"],
         [`a = ${number(geometry.notch)} mm`, width / 2 + font * 0.4, -geometry.notch / 2, "start"]]
      : [[`D = ${number(width)} mm`, width / 2, thickness + margin * 0.55, "middle"],
         [`H = ${number(height)} mm`, width + overhang + margin * 0.1, -height / 2, "start"]];
  if (test === "biaxial") {
    const ratio = spec.loading && spec.loading.stress_ratio != null && spec.loading.stress_ratio !== "" ? Number(spec.loading.stress_ratio) : 1;
    labels.push([`σ2 = ${number(ratio)} σ1`, width + thickness + font * 0.3, -height / 2 - font * 1.3, "start"]);
  }
  for (const [text, x, y, anchor] of labels) {
    root.append(svg("text", { x, y, "font-size": font, "text-anchor": anchor, class: "sketch-label" }, text));
  }
  if (largest > 0) {
    root.append(svg("text", { x: width / 2, y: -height / 2 + largest / 2 + font * 1.2, "font-size": font * 0.85,
                              "text-anchor": "middle", class: "sketch-label" }, `Ø ${number(largest)} mm`));
  }
  target.append(root);
  const cells = cell > 0 ? Math.round(area / (cell * cell)) : null;
  return { valid: true, test, largest, tooLarge, cells, cell };
}
