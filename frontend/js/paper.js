// The paper's results (paper §5.1) as drawn references. The values come from the API
// (GET /api/presets: each preset's `paper`, mesocrete.presets.PAPER_RESULTS); only how
// they look is decided here.
import { api } from "./api.js";

const SYMBOLS = { C1: "star", C2: "diamond" };
const PEAK_STRAIN_LINES = [
  { key: "rbsm_strain_at_peak", label: "reference RBSM [21]", color: "#6c3483" },
  { key: "dem_strain_at_peak", label: "DEM [22]", color: "#117864" },
];

function point(name, paper) {
  return { preset: name, stress_mpa: paper.peak_stress_mpa, strain: paper.strain_at_peak, symbol: SYMBOLS[name] || "circle" };
}

// The paper's point of one preset ({preset, stress_mpa, strain, symbol}), or null.
export async function paperPoint(preset) {
  if (!preset) return null;
  const found = await api.preset(preset).catch((error) => { if (error.status === 404) return null; throw error; });
  return found && found.paper ? point(found.name, found.paper) : null;
}

// Every preset's point and the reference models' peak strains: {points, peakStrains}.
export async function paperReferences() {
  const { data } = await api.presets();
  const points = [], peakStrains = [];
  for (const preset of data.filter((p) => p.paper)) {
    points.push(point(preset.name, preset.paper));
    for (const line of PEAK_STRAIN_LINES) {
      if (preset.paper[line.key] != null) peakStrains.push({ label: `${line.label} (${preset.name})`, strain: preset.paper[line.key], color: line.color });
    }
  }
  return { points, peakStrains };
}
