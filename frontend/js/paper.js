// The paper's results (mesocrete/presets.py PAPER_RESULTS, paper §5.1) drawn as references.
export const PAPER_REFERENCE = {
  points: [
    { preset: "C1", stress_mpa: 28.89, strain: 0.001833, symbol: "star" },
    { preset: "C2", stress_mpa: 28.37, strain: 0.002101, symbol: "diamond" },
  ],
  peakStrains: [
    { label: "reference RBSM [21] (C1)", strain: 0.00133, color: "#6c3483" },
    { label: "DEM [22] (C1)", strain: 0.00175, color: "#117864" },
  ],
};
