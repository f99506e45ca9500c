// Compare: the curves of the selected runs overlaid (one test at a time: a splitting
// stress and a bending load share no axes), for compression with the paper's reference
// points (C1, C2 strength and strain at peak; reference RBSM and DEM peak strains), and a
// table of their summaries.

import { api } from "./api.js";
import { loadPlotly, plotComparison, purgePlot } from "./curve_plot.js";
import { el, errorText, fixed, number, size } from "./format.js";
import { curveViews, testLabel, testOf } from "./lab_tests.js";
import { paperReferences } from "./paper.js";
import * as selection from "./selection.js";

export async function mount(container, { params }) {
  const fromHash = (params.get("ids") || "").split(",").map((s) => s.trim()).filter(Boolean);
  const ids = fromHash.length ? fromHash : selection.selected();
  if (fromHash.length) selection.setSelected(fromHash);
  container.append(el("h1", { text: "Compare runs" }));
  const message = el("p", { class: "status-line", role: "status", id: "compare-message" });
  container.append(message);
  if (!ids.length) {
    message.replaceChildren("No runs selected. Tick runs on the ", el("a", { href: "#/runs", text: "Runs page" }), " and choose “Compare selected”.");
    return;
  }
  message.textContent = `Loading ${ids.length} run${ids.length > 1 ? "s" : ""} …`;
  const plotly = loadPlotly();
  plotly.catch(() => {}); // shown where the plot would be
  const referencesLoaded = paperReferences();
  const loaded = await Promise.all(ids.map(async (id) => {
    try {
      const run = await api.run(id);
      if (run.status !== "finished") return { id, run, problem: `status ${run.status}` };
      return { id, run, curve: await api.curve(id) };
    } catch (error) {
      return { id, problem: errorText(error) };
    }
  }));
  let references;
  try {
    references = await referencesLoaded;
  } catch (error) {
    message.textContent = `Could not load the paper's reference values: ${errorText(error)}`;
    return;
  }
  if (!container.isConnected) return;
  const finished = loaded.filter((x) => x.curve);
  // One test per plot: the test of most runs (on a tie, the first selected run's).
  const byTest = new Map();
  for (const x of finished) {
    const test = testOf(x.run.spec);
    if (!byTest.has(test)) byTest.set(test, []);
    byTest.get(test).push(x);
  }
  const test = [...byTest.keys()].reduce((a, b) => (byTest.get(b).length > byTest.get(a).length ? b : a), [...byTest.keys()][0]);
  const ok = test ? byTest.get(test) : [];
  const otherTests = finished.filter((x) => !ok.includes(x));
  const problems = loaded.filter((x) => !x.curve);
  message.textContent = `${ok.length} run${ok.length === 1 ? "" : "s"} compared` + (test ? ` (${testLabel(test)})` : "") +
    (problems.length ? `; left out: ${problems.map((p) => `${p.run ? p.run.name || p.id : p.id} (${p.problem})`).join(", ")}` : ".");
  if (otherTests.length) {
    const groups = [...byTest.entries()];
    container.append(el("div", { class: "note", id: "compare-tests-notice", role: "note" },
      el("strong", { text: "These runs are of different tests. " }),
      `A curve compares runs of one test only, so this page shows the ${ok.length} ${testLabel(test)} run${ok.length === 1 ? "" : "s"} ` +
      `and leaves out ${otherTests.map((x) => `${x.run.name || x.id.slice(0, 8)} (${testLabel(testOf(x.run.spec))})`).join(", ")}. Compare one test: `,
      groups.map(([t, runs], i) => [i ? " · " : "", el("a", { href: `#/compare?ids=${runs.map((x) => x.id).join(",")}`, "data-test": t,
                                                             text: `the ${runs.length} ${testLabel(t)} run${runs.length === 1 ? "" : "s"}` })]).flat()));
  }

  const view = ok.length ? curveViews(test, ok[0].curve)[0] : null;
  const compression = test === "compression" || !test;
  const plot = el("div", { id: "compare-plot", class: "curve-plot wide", role: "figure", "data-test": test || "",
                           "aria-label": compression ? "Stress-strain curves of the selected runs with the paper's reference points"
                                                     : `${view.title}s of the selected ${testLabel(test)} runs` });
  const label = (x, i) => `${i + 1}. ${x.run.name || x.run.spec.name || x.id.slice(0, 8)}`;
  const series = ok.map((x, i) => ({ label: label(x, i), curve: x.curve }));
  container.append(plot);
  try {
    await plotly;
    await plotComparison(plot, series, compression ? references : null, view || undefined);
  } catch (error) {
    plot.append(el("p", { class: "error", text: errorText(error) }));
  }

  const runRows = ok.map((x, i) => {
    const s = x.run.summary || {};
    const remove = el("button", { type: "button", class: "icon", "aria-label": `Remove ${label(x, i)} from the comparison`, text: "×",
      onclick: () => { const rest = ids.filter((id) => id !== x.id); selection.setSelected(rest); location.hash = `#/compare?ids=${rest.join(",")}`; } });
    return el("tr", { "data-id": x.id },
      el("td", {}, el("a", { href: `#/run/${x.id}`, text: label(x, i) })),
      el("td", { text: testLabel(testOf(x.run.spec)) }),
      el("td", { text: x.run.preset || "–" }), el("td", { text: size(x.run) }),
      el("td", { class: "num", text: fixed(s.peak_stress_mpa, 2) }), el("td", { class: "num", text: number(s.strain_at_peak, 4) }),
      el("td", { class: "num", text: number(s.initial_modulus_mpa, 5) }), el("td", { class: "num", text: number(s.poisson_ratio, 3) }),
      el("td", { class: "num", text: s.n_cells != null ? s.n_cells.toLocaleString() : "–" }),
      el("td", { class: "num", text: s.n_aggregates != null ? String(s.n_aggregates) : "–" }),
      el("td", { class: "num", text: number(s.wall_time_s, 3) }), el("td", {}, remove));
  });
  const reference = (name, stress, strain) => el("tr", { class: "reference" },
    el("td", { text: name }), el("td", { text: "compression" }), el("td", { text: "" }), el("td", { text: "" }),
    el("td", { class: "num", text: stress == null ? "–" : fixed(stress, 2) }), el("td", { class: "num", text: number(strain, 4) }),
    el("td", { text: "" }), el("td", { text: "" }), el("td", { text: "" }), el("td", { text: "" }), el("td", { text: "" }), el("td", { text: "" }));
  const referenceRows = !compression ? [] : [
    ...references.points.map((p) => reference(`Paper, ${p.preset} (proposed model)`, p.stress_mpa, p.strain)),
    ...references.peakStrains.map((p) => reference(`Paper, ${p.label}`, null, p.strain)),
  ];
  container.append(el("h2", { text: "Summaries" }),
    el("table", { class: "compare-table", id: "compare-table" },
      el("thead", {}, el("tr", {}, ["Run", "Test", "Preset", "Size", "Peak stress (MPa)", "Strain at peak (−)", "E (MPa)", "ν (−)", "Cells", "Aggregates", "Wall time (s)", "Remove"]
        .map((t) => el("th", { scope: "col", text: t })))),
      el("tbody", {}, runRows), el("tbody", { class: "references" }, referenceRows)));
  return () => purgePlot(plot);
}
