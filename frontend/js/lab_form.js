// The form of a lab study (POST /api/studies, kind lab): the lab tests of one material.
// The material's main fields (their defaults, bounds and help from the OpenAPI schema of
// SpecimenSpec), the tests (StudyCreate's own list and default) and an optional cell size
// for every test. The API makes one run per test from its preset and validates the lot;
// its 422s are shown next to the field they name.

import { api, ApiError } from "./api.js";
import { el, errorText } from "./format.js";
import { boundsOf, effective } from "./schema.js";
import { suiteLabel } from "./lab_tests.js";

// The material fields offered (dotted paths of SpecimenSpec) and their labels.
const MATERIAL_FIELDS = [
  ["materials.mortar.tensile_strength_mpa", "Mortar tensile strength f_t"],
  ["materials.mortar.elastic_modulus_mpa", "Mortar elastic modulus E"],
  ["materials.mortar.poisson_ratio", "Mortar Poisson's ratio ν"],
  ["materials.aggregate_elastic_modulus_mpa", "Aggregate elastic modulus"],
  ["materials.interface_strength_factor", "Interface strength factor"],
  ["materials.crack_width_max_mm", "Crack width at zero tension w_max"],
];
const CELL_SIZE = "geometry.cell_size_mm";

// The schema of one dotted path of SpecimenSpec.
function fieldSchema(components, path) {
  let schema = effective(components.SpecimenSpec, components);
  for (const key of path.split(".")) schema = effective(schema.properties[key], components);
  return schema;
}

function unitText(path) {
  if (path.endsWith("_mpa")) return "MPa";
  if (path.endsWith("_mm")) return "mm";
  return "−";
}

export function labStudyForm(components) {
  const study = components.StudyCreate.properties;
  const choices = study.tests.items.enum;
  const chosen = new Set(study.tests.default || choices);
  const inputs = new Map();
  const errors = new Map();

  function numberField(path, label, schema, { value, help }) {
    const id = `lab-${path.replaceAll(".", "-")}`;
    const input = el("input", { type: "number", id, name: path, step: "any", value: value ?? "",
                                "aria-describedby": `${id}-help` });
    const error = el("p", { class: "field-error", role: "alert", hidden: true, "data-error-for": path });
    inputs.set(path, input);
    errors.set(path, error);
    const bounds = boundsOf(schema);
    return el("div", { class: "field" },
      el("label", { for: id }, label, " ", el("span", { class: "unit", text: `(${unitText(path)})` })),
      input,
      el("p", { class: "help", id: `${id}-help`, text: `${help}${bounds ? ` (${bounds})` : ""}` }),
      error);
  }

  const materialFields = MATERIAL_FIELDS.map(([path, label]) => {
    const schema = fieldSchema(components, path);
    return numberField(path, label, schema, { value: schema.default, help: schema.description || "" });
  });
  const cellSchema = fieldSchema(components, CELL_SIZE);
  const cellField = numberField(CELL_SIZE, "Cell size of every test", cellSchema, {
    value: "", help: "Empty: each preset's own. Coarser cells run much quicker (a first look)." });
  const boxes = choices.map((name) => el("label", {},
    el("input", { type: "checkbox", name: "tests", value: name, checked: chosen.has(name) }), " ", suiteLabel(name)));
  const testsError = el("p", { class: "field-error", role: "alert", hidden: true, "data-error-for": "tests" });
  errors.set("tests", testsError);
  const name = el("input", { type: "text", id: "lab-name", name: "name", maxlength: 120, placeholder: "lab tests" });
  const topError = el("div", { class: "form-error", role: "alert", hidden: true, id: "lab-form-error" });
  const submit = el("button", { type: "submit", class: "primary", id: "lab-submit", text: "Run the lab tests" });

  const form = el("form", { class: "spec-form lab-form", id: "lab-form", novalidate: true,
                            "aria-label": "Lab tests of one material" },
    el("fieldset", { class: "group" }, el("legend", { text: "Material" }),
      el("p", { class: "group-help", text: "The mix every test is run on (the presets' own concrete by default)." }),
      materialFields),
    el("fieldset", { class: "group" }, el("legend", { text: "Tests" }),
      el("p", { class: "group-help", text: (study.tests.description || "").replace(/^lab: t/, "T") }),
      el("div", { class: "test-choices", role: "group", "aria-label": "Tests" }, boxes), testsError),
    el("fieldset", { class: "group" }, el("legend", { text: "Runs" }), cellField,
      el("div", { class: "field" }, el("label", { for: "lab-name", text: "Study name" }), name)),
    topError,
    el("div", { class: "actions" }, submit));

  function clearErrors() {
    topError.hidden = true;
    for (const [path, error] of errors) {
      error.hidden = true;
      error.textContent = "";
      if (inputs.has(path)) inputs.get(path).removeAttribute("aria-invalid");
    }
  }
  function setError(path, message) {
    const error = errors.get(path);
    error.hidden = false;
    error.textContent = error.textContent ? `${error.textContent}; ${message}` : message;
    if (inputs.has(path)) inputs.get(path).setAttribute("aria-invalid", "true");
  }
  function showTop(message) {
    topError.hidden = false;
    topError.textContent = message;
  }

  form.addEventListener("submit", async (event) => {
    event.preventDefault();
    clearErrors();
    const body = { kind: "lab", material: {}, overrides: {},
                   tests: boxes.map((label) => label.querySelector("input")).filter((b) => b.checked).map((b) => b.value) };
    let problems = 0;
    for (const [path, input] of inputs) {
      if (input.validity.badInput) { setError(path, "Not a number."); problems += 1; continue; }
      if (input.value === "") continue;
      (path === CELL_SIZE ? body.overrides : body.material)[path] = Number(input.value);
    }
    if (!body.tests.length) { setError("tests", "Choose at least one test."); problems += 1; }
    if (problems) { showTop(`The study was not sent: ${problems} problem${problems > 1 ? "s" : ""} marked above.`); return; }
    if (name.value.trim()) body.name = name.value.trim();
    submit.disabled = true;
    submit.textContent = "Submitting …";
    try {
      const answer = await api.submitStudy(body);
      location.hash = `#/study/${answer.id}`;
    } catch (error) {
      if (error instanceof ApiError && error.status === 422 && Array.isArray(error.detail)) {
        // A message names the field it is about (e.g. "materials.mortar.poisson_ratio = …").
        const unplaced = [];
        for (const item of error.detail) {
          const message = String(item.msg || "invalid");
          const path = [...inputs.keys()].find((p) => message.includes(p)) ||
                       ((item.loc || [])[1] === "tests" ? "tests" : null);
          if (path) setError(path, message);
          else unplaced.push(message);
        }
        showTop(`The study was not accepted${unplaced.length ? `: ${unplaced.join("; ")}` : " (marked above)"}.`);
      } else {
        showTop(`Submission failed: ${errorText(error)}`);
      }
    } finally {
      submit.disabled = false;
      submit.textContent = "Run the lab tests";
    }
  });
  return form;
}
