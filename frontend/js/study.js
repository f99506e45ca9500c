// Study page (#/study/<id>): the points of a parameter study (POST /api/studies) with
// their runs' status and results, polled until every run has ended; for a seed study the
// mean, spread and standard error (computed by the API), and a plot of strength and strain
// at peak per point; for a convergence study each run's error against its reference over
// its time for that question, with the Pareto front the API computed joined; for a lab
// study (the lab tests of one material) each test's curve on its own axes side by side,
// each test's own result and the validation table (both computed by the API).
// "Compare the finished runs" opens their curves on the Compare page.

import { api } from "./api.js";
import { loadPlotly, plotCurveView, purgePlot } from "./curve_plot.js";
import { el, errorText, fixed, number } from "./format.js";
import { curveViews, suiteLabel, suiteTest } from "./lab_tests.js";

const POLL_MS = 1500;
const ENDED = new Set(["finished", "failed", "canceled"]);
const STATISTICS = [
  ["strength_mpa", "Strength (MPa)", 4],
  ["strain_at_peak", "Strain at peak (−)", 4],
  ["initial_modulus_mpa", "Initial modulus (MPa)", 5],
];
const KIND_TEXT = {
  seeds: "The same specimen over several geometry seeds (aggregate layouts)",
  sweep: "One spec field over a list of values",
  convergence: "Speed against error: cell size, load increment, tolerance and time-step safety",
  lab: "The lab tests of one material, side by side",
};

export async function mount(container, { arg }) {
  const studyId = arg;
  const heading = el("h1", { text: "Study" });
  const message = el("p", { class: "status-line", role: "status", id: "study-message", text: "Loading …" });
  const links = el("div", { id: "study-links" });
  const statistics = el("div", { id: "study-statistics-holder" });
  const plot = el("div", { id: "study-plot", class: "curve-plot wide", role: "figure",
                           "aria-label": "Strength and strain at peak of each point of the study" });
  const lab = el("div", { id: "study-lab" });
  const points = el("div", { id: "study-points-holder" });
  container.append(heading, message, links, statistics, lab, plot, points);
  let timer = null;
  let stopped = false;
  let drawn = "";
  // A lab study's figures, one per run (built once; each drawn when its run finishes).
  const labFigures = new Map();

  async function load() {
    let study;
    try {
      study = await api.study(studyId);
    } catch (error) {
      if (stopped) return;
      message.textContent = error.status === 404 ? `There is no study ${studyId}.` : `Could not load the study: ${errorText(error)}`;
      message.classList.add("error");
      if (error.status !== 404) timer = setTimeout(load, 3 * POLL_MS);
      return;
    }
    if (stopped || !container.isConnected) return;
    render(study);
    if (study.runs.some((run) => !ENDED.has(run.status))) timer = setTimeout(load, POLL_MS);
  }

  function render(study) {
    heading.textContent = `Study: ${study.name || study.kind}`;
    const ended = study.runs.filter((run) => ENDED.has(run.status)).length;
    message.classList.remove("error");
    message.textContent = `${KIND_TEXT[study.kind] || study.kind}. ${study.finished} of ${study.count} runs finished` +
      (ended > study.finished ? `, ${ended - study.finished} failed or canceled` : "") +
      (ended < study.count ? "; updating …" : ".");
    const finishedIds = study.runs.filter((run) => run.status === "finished").map((run) => run.id);
    links.replaceChildren(finishedIds.length
      ? el("p", {}, el("a", { id: "study-compare", href: `#/compare?ids=${finishedIds.join(",")}`,
                              text: `Compare the ${finishedIds.length} finished run${finishedIds.length === 1 ? "" : "s"}` }))
      : "");
    statistics.replaceChildren(study.statistics ? statisticsTable(study.statistics) : "");
    points.replaceChildren(pointsTable(study));
    if (study.kind === "lab") {
      plot.hidden = true;
      renderLab(study);
      return;
    }
    // Polling re-renders the tables; the plot is redrawn only when a run has finished.
    const key = finishedIds.join(",");
    if (!finishedIds.length || key === drawn) return;
    drawn = key;
    loadPlotly().then(() => {
      if (stopped) return;
      if (study.kind === "convergence") drawConvergence(plot, study);
      else drawPoints(plot, study);
    }, (error) => plot.replaceChildren(el("p", { class: "error", text: errorText(error) })));
  }

  function renderLab(study) {
    if (!labFigures.size) {
      const grid = el("div", { class: "lab-curves", id: "lab-curves" });
      for (const run of study.runs) {
        const status = el("span", { class: "badge" });
        const target = el("div", { class: "curve-plot", role: "figure", "data-name": run.label,
                                   "aria-label": `${suiteLabel(run.label)}: the curve of its run` });
        grid.append(el("figure", { class: "lab-curve", "data-name": run.label },
          el("figcaption", {}, el("a", { href: `#/run/${run.id}`, text: suiteLabel(run.label) }), " ", status),
          target));
        labFigures.set(run.id, { status, target, drawn: false });
      }
      lab.replaceChildren(el("h2", { text: "Each test on its own axes" }), grid,
                          el("div", { id: "lab-results-holder" }), el("div", { id: "lab-validation-holder" }));
    }
    for (const run of study.runs) {
      const figure = labFigures.get(run.id);
      if (!figure) continue;
      figure.status.className = `badge status-${run.status}`;
      figure.status.textContent = run.status;
      if (run.status === "finished" && !figure.drawn) {
        figure.drawn = true;
        drawLabCurve(figure.target, run);
      }
    }
    lab.querySelector("#lab-results-holder").replaceChildren(study.results ? labResultsTable(study.results) : "");
    lab.querySelector("#lab-validation-holder").replaceChildren(
      study.validation ? validationTable(study.validation)
        : study.results ? el("p", { class: "help", id: "lab-validation-pending", text: "The validation table follows once every run has ended." }) : "");
  }

  async function drawLabCurve(target, run) {
    try {
      const [curve] = await Promise.all([api.curve(run.id), loadPlotly()]);
      if (stopped) return;
      const test = (run.summary && run.summary.test) || suiteTest(run.label);
      await plotCurveView(target, curve, curveViews(test, curve)[0]);
    } catch (error) {
      if (!stopped) target.replaceChildren(el("p", { class: "error", text: `Could not draw the curve: ${errorText(error)}` }));
    }
  }

  await load();
  return () => {
    stopped = true;
    clearTimeout(timer);
    purgePlot(plot);
    labFigures.forEach((figure) => purgePlot(figure.target));
  };
}

// Each finished test's own result (the API's lab_suite.suite_table).
function labResultsTable(results) {
  return el("section", {},
    el("h2", { text: "Results" }),
    el("table", { class: "compare-table", id: "lab-results" },
      el("thead", {}, el("tr", {}, ["Test", "Preset", "Result", "Value", "Peak stress (MPa)", "Wall time (s)", "Warnings"]
        .map((t) => el("th", { scope: "col", text: t })))),
      el("tbody", {}, results.map((row) => el("tr", { "data-name": row.name },
        el("td", {}, el("a", { href: `#/run/${row.id}`, text: suiteLabel(row.name) })),
        el("td", { text: row.preset || "–" }),
        el("td", { text: row.result }),
        el("td", { class: "num", text: number(row.value, 4) }),
        el("td", { class: "num", text: fixed(row.peak_stress_mpa, 2) }),
        el("td", { class: "num", text: number(row.wall_time_s, 3) }),
        el("td", { class: "num", text: String(row.warnings) }))))));
}

// Each result against what it should be near (the API's lab_suite.validation_rows).
function validationTable(rows) {
  return el("section", {},
    el("h2", { text: "Validation" }),
    el("table", { class: "compare-table", id: "lab-validation" },
      el("thead", {}, el("tr", {}, ["Quantity", "Model", "Reference", "Model / reference", "Reference is", "Note"]
        .map((t) => el("th", { scope: "col", text: t })))),
      el("tbody", {}, rows.map((row) => el("tr", {},
        el("th", { scope: "row", text: row.quantity }),
        el("td", { class: "num", text: number(row.model, 3) }),
        el("td", { class: "num", text: number(row.reference, 3) }),
        el("td", { class: "num", text: number(row.ratio, 3) }),
        el("td", { text: row.source }),
        el("td", { text: row.note || "" }))))));
}

function statisticsTable(statistics) {
  const rows = STATISTICS.filter(([key]) => statistics[key]).map(([key, label, digits]) => {
    const s = statistics[key];
    return el("tr", { "data-quantity": key },
      el("th", { scope: "row", text: label }),
      el("td", { class: "num", text: String(s.n) }),
      el("td", { class: "num", "data-stat": "mean", text: number(s.mean, digits) }),
      el("td", { class: "num", text: number(s.sd, 3) }),
      el("td", { class: "num", text: s.cv == null ? "–" : `${fixed(100 * s.cv, 1)} %` }),
      el("td", { class: "num", text: number(s.standard_error, 3) }),
      el("td", { class: "num", text: `${number(s.min, digits)} – ${number(s.max, digits)}` }));
  });
  return el("section", {},
    el("h2", { text: "Over the finished runs" }),
    el("table", { class: "compare-table", id: "study-statistics" },
      el("thead", {}, el("tr", {}, ["Quantity", "Runs", "Mean", "Standard deviation", "Coefficient of variation", "Standard error of the mean", "Range"]
        .map((t) => el("th", { scope: "col", text: t })))),
      el("tbody", {}, rows)));
}

function pointsTable(study) {
  const errorKeys = [...new Set(study.runs.flatMap((run) => Object.keys(run.errors || {})))];
  const rows = study.runs.map((run) => {
    const s = run.summary || {};
    return el("tr", { "data-id": run.id, "data-status": run.status },
      el("td", {}, el("a", { href: `#/run/${run.id}`, text: run.label })),
      el("td", {}, el("span", { class: `badge status-${run.status}`, text: run.status })),
      el("td", { class: "num", text: fixed(s.peak_stress_mpa, 2) }),
      el("td", { class: "num", text: number(s.strain_at_peak, 4) }),
      el("td", { class: "num", text: number(s.initial_modulus_mpa, 5) }),
      el("td", { class: "num", text: number(s.wall_time_s, 3) }),
      errorKeys.map((key) => el("td", { class: "num", text: run.errors && run.errors[key] != null ? `${number(100 * run.errors[key], 3)} %` : "–" })),
      el("td", { text: (run.roles || []).join(", ") }));
  });
  return el("section", {},
    el("h2", { text: "Points" }),
    el("table", { class: "compare-table", id: "study-points" },
      el("thead", {}, el("tr", {}, ["Point", "Status", "Peak stress (MPa)", "Strain at peak (−)", "E (MPa)", "Wall time (s)",
                                     ...errorKeys.map((key) => `Error: ${key.replaceAll("_", " ")}`), "Roles"]
        .map((t) => el("th", { scope: "col", text: t })))),
      el("tbody", {}, rows)));
}

function drawPoints(target, study) {
  const finished = study.runs.filter((run) => run.status === "finished" && run.summary);
  const labels = finished.map((run) => run.label);
  const traces = [
    { name: "strength", x: labels, y: finished.map((run) => run.summary.peak_stress_mpa), mode: "markers",
      marker: { color: "#2b5d8a", size: 10 }, hovertemplate: "%{x}<br>σ = %{y:.2f} MPa<extra></extra>" },
    { name: "strain at peak", x: labels, y: finished.map((run) => run.summary.strain_at_peak), mode: "markers", yaxis: "y2",
      marker: { color: "#c05a00", size: 9, symbol: "diamond" }, hovertemplate: "%{x}<br>ε = %{y:.3e}<extra></extra>" },
  ];
  const mean = study.statistics && study.statistics.strength_mpa;
  if (mean && labels.length > 1) {
    traces.push({ name: "mean strength", x: [labels[0], labels[labels.length - 1]], y: [mean.mean, mean.mean], mode: "lines",
                  line: { color: "#2b5d8a", dash: "dash", width: 1 }, hoverinfo: "skip" });
  }
  const layout = {
    margin: { l: 64, r: 72, t: 16, b: 72 },
    xaxis: { type: "category", automargin: true },
    yaxis: { title: { text: "Strength (MPa)" }, rangemode: "tozero" },
    yaxis2: { title: { text: "Strain at peak (−)" }, overlaying: "y", side: "right", rangemode: "tozero", tickformat: ".2e" },
    legend: { orientation: "h", y: -0.3 },
    paper_bgcolor: "#ffffff", plot_bgcolor: "#ffffff",
  };
  return window.Plotly.react(target, traces, layout, { displaylogo: false, responsive: true });
}

const ERROR_COLORS = { modulus_error: "#2b5d8a", strength_error: "#c05a00", curve_error: "#7a3a8a" };
// The study's questions and the error that judges each (mesocrete.studies.metrics).
const QUESTIONS = [["modulus", "modulus_error"], ["peak", "strength_error"], ["full", "curve_error"]];

// Each run's error against its time for every question, and the Pareto front the API
// computed (mesocrete.studies.convergence.evaluate): the browser only draws.
function drawConvergence(target, study) {
  const finished = study.runs.filter((run) => run.status === "finished" && run.errors && run.times);
  const traces = [];
  for (const [question, key] of QUESTIONS) {
    // A reference's own error is 0, which a log axis cannot show: it is left out.
    const points = finished.filter((run) => run.errors[key] > 0 && run.times[question] > 0)
      .map((run) => ({ time: run.times[question], error: 100 * run.errors[key], label: run.label }));
    if (!points.length) continue;
    const color = ERROR_COLORS[key];
    const name = key.replace("_error", "").replaceAll("_", " ");
    traces.push({ name: `${name} error`, legendgroup: key, x: points.map((p) => p.time), y: points.map((p) => p.error),
                  text: points.map((p) => p.label), mode: "markers", marker: { color, size: 9 },
                  hovertemplate: "%{text}<br>%{x:.2f} s, %{y:.3g} %<extra></extra>" });
    const byLabel = new Map(points.map((p) => [p.label, p]));
    const front = ((study.pareto || {})[question] || []).map((label) => byLabel.get(label)).filter(Boolean);
    traces.push({ name: `${name}: fastest for its error`, legendgroup: key, showlegend: false,
                  x: front.map((p) => p.time), y: front.map((p) => p.error), mode: "lines",
                  line: { color, width: 1, shape: "hv" }, hoverinfo: "skip" });
  }
  const layout = {
    margin: { l: 64, r: 24, t: 16, b: 72 },
    xaxis: { title: { text: "Time to the question's answer (s; the study's work measure)" }, type: "log" },
    yaxis: { title: { text: "Error against the reference (%)" }, type: "log" },
    legend: { orientation: "h", y: -0.3 },
    paper_bgcolor: "#ffffff", plot_bgcolor: "#ffffff",
  };
  target.setAttribute("aria-label", "Error against time of each run of the convergence study for each question, with the Pareto front of each");
  return window.Plotly.react(target, traces, layout, { displaylogo: false, responsive: true });
}
