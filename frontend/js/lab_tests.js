// The lab tests (SpecimenSpec loading.test, docs/LAB_TESTS.md) as the pages show them:
// their names, the spec fields each one uses, the curves each one plots and the summary
// results it reports. The physics stays in the core; this is only how the browser shows
// what the API computed.

export const TESTS = ["compression", "tension", "splitting", "bending", "biaxial"];

export const TEST_LABELS = {
  compression: "uniaxial compression",
  tension: "direct tension",
  splitting: "splitting (Brazilian disc)",
  bending: "notched three-point bending",
  biaxial: "biaxial compression",
};

// The spec fields that only some tests use (SpecimenSpec refuses them elsewhere; a
// service test checks this table against it). The form shows them only for those tests.
export const TEST_FIELDS = {
  "geometry.span_mm": ["bending"],
  "geometry.notch_depth_mm": ["bending"],
  "geometry.bearing_width_mm": ["splitting", "bending"],
  "loading.stress_ratio": ["biaxial"],
  "loading.control": ["bending"],
};

// The form's labels of the geometry fields where a test reads them differently.
export const FIELD_LABELS = {
  splitting: { "geometry.width_mm": "Diameter D", "geometry.height_mm": "Height (= diameter)" },
  bending: { "geometry.width_mm": "Beam length", "geometry.height_mm": "Beam depth d" },
};

// A run's test: the spec's loading.test (runs archived before the tests existed were
// compression runs).
export function testOf(spec) {
  return (spec && spec.loading && spec.loading.test) || "compression";
}

export function testLabel(test) {
  return TEST_LABELS[test] || test;
}

// The test-dependent geometry the sketch draws, where the spec leaves it out: the
// defaults SpecimenSpec fills in (spec._test_defaults).
export function testGeometry(test, geometry) {
  const width = Number(geometry.width_mm), height = test === "splitting" ? width : Number(geometry.height_mm);
  const given = (key, fallback) => {
    const value = geometry[key];
    return value === null || value === undefined || value === "" ? fallback : Number(value);
  };
  const out = { width, height };
  if (test === "splitting") out.bearing = given("bearing_width_mm", width / 12);
  if (test === "bending") {
    out.span = given("span_mm", 3 * height);
    out.notch = given("notch_depth_mm", height / 2);
    out.bearing = given("bearing_width_mm", height / 10);
  }
  return out;
}

// The curves a run of each test can show (the first is the default): x and y columns of
// the curve (mesocrete/mechanics/result.py), axis titles, and extra y columns drawn with
// their own names.
const STRESS_STRAIN = { id: "stress-strain", label: "Stress–strain", x: "strain", y: "stress_mpa" };
export const CURVE_VIEWS = {
  compression: [
    { ...STRESS_STRAIN, title: "Stress–strain curve", xTitle: "Axial strain (−)", yTitle: "Axial stress σ = F/(W·t) (MPa)", name: "σ" },
  ],
  tension: [
    { ...STRESS_STRAIN, title: "Stress–strain curve", xTitle: "Axial strain (−)", yTitle: "Tensile stress σ = F/(W·t) (MPa)", name: "σ" },
  ],
  splitting: [
    { ...STRESS_STRAIN, title: "Splitting stress–strain curve", xTitle: "Nominal strain δ/D (−)",
      yTitle: "Splitting stress 2P/(πDt) (MPa)", name: "2P/(πDt)" },
  ],
  bending: [
    { id: "load-cmod", label: "Load–CMOD", title: "Load–CMOD curve", x: "cmod_mm", y: "force_n",
      xTitle: "Crack mouth opening CMOD (mm)", yTitle: "Load P (N)", name: "P", xUnit: "mm", yUnit: "N" },
    { id: "load-deflection", label: "Load–deflection", title: "Load–deflection curve", x: "displacement_mm", y: "force_n",
      xTitle: "Midspan deflection (mm)", yTitle: "Load P (N)", name: "P", xUnit: "mm", yUnit: "N" },
    { ...STRESS_STRAIN, label: "Flexural stress–strain", title: "Flexural stress–strain curve", xTitle: "Nominal strain δ/d (−)",
      yTitle: "Net-section flexural stress 3PS/(2t(d−a)²) (MPa)", name: "σ_f" },
  ],
  biaxial: [
    { ...STRESS_STRAIN, title: "Stress–strain curve", xTitle: "Axial strain (−)", yTitle: "Compressive stress (MPa)",
      name: "σ1 (axial)", extra: [{ y: "lateral_stress_mpa", name: "σ2 (lateral)" }] },
  ],
};

// The views of a test whose columns the curve has.
export function curveViews(test, curve) {
  const columns = curve && curve.data ? curve.data : {};
  const views = (CURVE_VIEWS[test] || CURVE_VIEWS.compression)
    .filter((v) => columns[v.x] && columns[v.y])
    .map((v) => ({ ...v, extra: (v.extra || []).filter((e) => columns[e.y]) }));
  return views.length ? views : [CURVE_VIEWS.compression[0]];
}

// Summary results of each test (mesocrete/simulation.py test_results), shown after the
// common ones: [key, label, unit].
export const TEST_SUMMARY_ROWS = {
  compression: [
    ["volumetric_reversal_stress_ratio", "Stress at volumetric reversal / peak stress", "−"],
    ["volumetric_reversal_strain", "Strain at volumetric reversal", "−"],
  ],
  tension: [["tensile_strength_mpa", "Tensile strength", "MPa"]],
  splitting: [
    ["splitting_strength_mpa", "Splitting tensile strength 2P/(πDt)", "MPa"],
    ["bearing_width_mm", "Bearing strip width", "mm"],
  ],
  bending: [
    ["flexural_strength_mpa", "Flexural strength (net section)", "MPa"],
    ["cmod_at_peak_mm", "CMOD at peak", "mm"],
    ["work_of_fracture_n_mm", "Work of fracture", "N·mm"],
    ["fracture_energy_n_per_m", "Fracture energy G_F", "N/m"],
    ["final_force_fraction", "Final load / peak load", "−"],
  ],
  biaxial: [
    ["stress_ratio", "Stress ratio σ2/σ1 (spec)", "−"],
    ["stress_ratio_at_peak", "Stress ratio σ2/σ1 at peak", "−"],
    ["uniaxial_strength_mpa", "Uniaxial strength of the same specimen", "MPa"],
    ["biaxial_strength_ratio", "Biaxial / uniaxial strength", "−"],
  ],
};

// The drawn plates' roles (mesh.plates[].role, mechanics/setups.py).
export const PLATE_ROLES = {
  fixed: { color: "#5b6470", text: "fixed" },
  driven: { color: "#1f4e79", text: "driven (displacement control)" },
  servo: { color: "#b5651d", text: "servo (holds the lateral stress)" },
};

// A lab study's entries (mesocrete.studies.lab_suite.SUITE_PRESETS): a test, or
// biaxial-0.5 (the biaxial test at σ2/σ1 = 0.5).
export function suiteTest(name) {
  return name === "biaxial-0.5" ? "biaxial" : name;
}

export function suiteLabel(name) {
  if (name === "biaxial-0.5") return `${testLabel("biaxial")}, σ2/σ1 = 0.5`;
  if (name === "biaxial") return `${testLabel("biaxial")}, σ2/σ1 = 1`;
  return testLabel(name);
}
