// Stress-strain plots with plotly.js (served at /vendor/plotly.min.js from the pinned
// plotly Python package). Compression positive (DESIGN §2). plotly.js is 4.8 MB: only a
// page that draws a plot loads it (loadPlotly), and a page purges its plots when left.

// The version of the pinned plotly package's plotly.js (tests check it against the
// served file); in the URL, so a browser's cached copy never outlives a version bump.
export const PLOTLY_JS_VERSION = "4.1.1";
export const PLOTLY_URL = `vendor/plotly.min.js?v=${PLOTLY_JS_VERSION}`;
let loading = null;

function plotlyReady() { return typeof window.Plotly !== "undefined"; }

// Resolves once window.Plotly exists (the script is added to the page on the first call);
// rejects with a message naming the URL if it cannot be loaded.
export function loadPlotly() {
  if (plotlyReady()) return Promise.resolve(window.Plotly);
  if (!loading) {
    loading = new Promise((resolve, reject) => {
      const script = document.createElement("script");
      script.src = PLOTLY_URL;
      script.onload = () => (plotlyReady() ? resolve(window.Plotly) : reject(new Error(`${PLOTLY_URL} defined no Plotly`)));
      script.onerror = () => { script.remove(); loading = null; reject(new Error(`plotly.js is not available at /${PLOTLY_URL}`)); };
      document.head.append(script);
    });
  }
  return loading;
}

// Frees a plot's listeners and WebGL/SVG state (a page calls it in its cleanup).
export function purgePlot(target) {
  if (plotlyReady() && target && target.data) window.Plotly.purge(target);
}

const BASE_LAYOUT = {
  margin: { l: 64, r: 16, t: 16, b: 52 },
  xaxis: { title: { text: "Axial strain (−)" }, exponentformat: "e", zeroline: false },
  yaxis: { title: { text: "Axial stress (MPa)" }, rangemode: "tozero" },
  hovermode: "closest",
  legend: { orientation: "h", y: -0.22 },
  paper_bgcolor: "#ffffff",
  plot_bgcolor: "#ffffff",
};
const CONFIG = { displaylogo: false, responsive: true, modeBarButtonsToRemove: ["select2d", "lasso2d"] };

// One run: the curve, its frames as small dots, the current frame as a marker, and the
// paper's point for the run's preset (`reference`, from /api/presets) if it has one.
export function plotRunCurve(target, curve, frames, { reference } = {}) {
  const traces = [
    { name: "stress-strain", x: curve.data.strain, y: curve.data.stress_mpa, mode: "lines",
      line: { color: "#2b5d8a", width: 2 }, hovertemplate: "ε = %{x:.3e}<br>σ = %{y:.2f} MPa<extra></extra>" },
    { name: "frames", x: frames.map((f) => f.strain), y: frames.map((f) => f.stress_mpa), mode: "markers",
      marker: { color: "#9aa6b2", size: 6 }, hovertemplate: "frame %{customdata}<br>ε = %{x:.3e}<extra></extra>",
      customdata: frames.map((f) => f.index) },
    { name: "current frame", x: [], y: [], mode: "markers",
      marker: { color: "#d0001a", size: 13, line: { color: "#fff", width: 2 } }, hoverinfo: "skip" },
  ];
  if (reference) {
    traces.push({ name: `paper ${reference.preset}`, x: [reference.strain], y: [reference.stress_mpa], mode: "markers",
                  marker: { symbol: "star", size: 14, color: "#222" } });
  }
  return window.Plotly.newPlot(target, traces, BASE_LAYOUT, CONFIG);
}

export function moveMarker(target, frame) {
  if (!plotlyReady() || !target.data) return;
  window.Plotly.restyle(target, { x: [[frame.strain]], y: [[frame.stress_mpa]] }, [2]);
}

// Clicking anywhere on the curve (or a frame dot) reports the strain clicked.
export function onCurveClick(target, handler) {
  target.on("plotly_click", (event) => {
    const point = event.points && event.points[0];
    if (point) handler(point.x);
  });
}

const COLORS = ["#2b5d8a", "#c0392b", "#27ae60", "#8e44ad", "#d35400", "#16a085", "#7f8c8d", "#b7950b"];

// Several runs overlaid, with the paper's reference points and peak strains
// (`references`: paperReferences() of paper.js).
export function plotComparison(target, series, references) {
  const traces = series.map((s, i) => ({
    name: s.label, x: s.curve.data.strain, y: s.curve.data.stress_mpa, mode: "lines",
    line: { color: COLORS[i % COLORS.length], width: 2 },
    hovertemplate: `${s.label}<br>ε = %{x:.3e}<br>σ = %{y:.2f} MPa<extra></extra>`,
  }));
  const top = Math.max(30, ...series.map((s) => Math.max(...s.curve.data.stress_mpa)));
  for (const p of references.points) {
    traces.push({ name: `paper ${p.preset}: ${p.stress_mpa} MPa at ${p.strain}`, x: [p.strain], y: [p.stress_mpa],
                  mode: "markers", marker: { symbol: p.symbol, size: 13, color: "#111" } });
  }
  for (const line of references.peakStrains) {
    traces.push({ name: `${line.label} peak strain ${line.strain}`, x: [line.strain, line.strain], y: [0, top * 1.05],
                  mode: "lines", line: { color: line.color, dash: "dash", width: 1.5 } });
  }
  return window.Plotly.newPlot(target, traces, BASE_LAYOUT, CONFIG);
}
