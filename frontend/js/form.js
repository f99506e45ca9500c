// New simulation: a form generated from the SpecimenSpec JSON schema (OpenAPI), filled
// from a preset, a past run or the defaults; the fields of the chosen lab test only
// (loading.test, lab_tests.js); a live sketch; the API's 422 messages shown next to their
// fields; on success, the run's page.

import { api, ApiError } from "./api.js";
import { duration, el, errorText, number } from "./format.js";
import { boundsOf, defaultsOf, effective, labelOf, unitOf } from "./schema.js";
import { drawSketch } from "./sketch.js";
import { derivedValue, FIELD_LABELS, TEST_FIELDS, TEST_LABELS, TEST_RULES, testLabel, TESTS } from "./lab_tests.js";

let uid = 0;
const idFor = (path) => `f-${path.replace(/[^A-Za-z0-9]+/g, "-")}-${++uid}`;

class SpecForm {
  constructor(components) {
    this.components = components;
    this.schema = components.SpecimenSpec;
    this.fields = new Map();   // path -> {input, schema, error, row}
    this.groups = new Map();   // path -> {error, node}  (objects and arrays)
    this.arrays = new Map();   // path -> {schema, body, add}
    this.onChange = () => {};
  }

  render() {
    const root = el("div", { class: "spec-fields" });
    this.renderObject(this.schema, "spec", root, "Specimen", true);
    return root;
  }

  errorSlot(path) {
    return el("p", { class: "field-error", id: idFor(`${path}-error`), role: "alert", hidden: true, "data-error-for": path });
  }

  renderObject(schema, path, parent, title, isRoot = false) {
    const s = effective(schema, this.components);
    const error = this.errorSlot(path);
    const node = isRoot ? el("div", { class: "spec-root", "data-path": path })
                        : el("fieldset", { class: "group", "data-path": path },
                             el("legend", { text: title }));
    if (s.description && !isRoot) node.append(el("p", { class: "group-help", text: s.description }));
    node.append(error);
    this.groups.set(path, { error, node });
    // The root's own plain fields (the label) get a fieldset of their own.
    const leaves = isRoot ? el("fieldset", { class: "group" }, el("legend", { text: title })) : node;
    if (isRoot) node.append(leaves);
    for (const [key, property] of Object.entries(s.properties || {})) {
      const child = effective(property, this.components);
      const childPath = `${path}.${key}`;
      if (child.type === "object" && child.properties) this.renderObject(property, childPath, node, labelOf(key));
      else if (child.type === "array" && child.items) this.renderArray(child, childPath, node, key);
      else leaves.append(this.renderField(child, childPath, key));
    }
    parent.append(node);
  }

  renderField(schema, path, key) {
    const id = idFor(path);
    const unit = unitOf(schema.description, key);
    const error = this.errorSlot(path);
    const helpId = `${id}-help`;
    const help = [schema.description || ""];
    if (schema.default !== undefined && schema.default !== null) help.push(`Default: ${JSON.stringify(schema.default)}.`);
    else if (schema.nullable) help.push("Default: empty.");
    const bounds = boundsOf(schema);
    if (bounds) help.push(`Allowed: ${bounds}.`);
    let input;
    if (schema.type === "boolean") {
      input = el("input", { type: "checkbox", id, name: path });
    } else if (schema.enum) {
      const names = OPTION_LABELS[path] || {};
      input = el("select", { id, name: path }, schema.enum.map((v) => el("option", { value: v, text: names[v] || v })));
    } else if (schema.type === "number" || schema.type === "integer") {
      input = el("input", { type: "number", id, name: path, step: schema.type === "integer" ? "1" : "any",
                            inputmode: schema.type === "integer" ? "numeric" : "decimal",
                            placeholder: schema.default !== undefined && schema.default !== null ? String(schema.default) : (schema.nullable ? "empty" : "") });
    } else {
      input = el("input", { type: "text", id, name: path, maxlength: schema.maxLength, placeholder: schema.nullable ? "empty" : "" });
    }
    input.setAttribute("aria-describedby", `${helpId} ${error.id}`);
    input.addEventListener("input", () => this.changed(path));
    input.addEventListener("change", () => this.changed(path));
    const labelText = el("span", { class: "label-text", text: labelOf(key) });
    const label = el("label", { for: id }, labelText, unit ? el("span", { class: "unit", text: ` (${unit})` }) : null);
    const row = el("div", { class: schema.type === "boolean" ? "field field-check" : "field", "data-path": path },
      label, input, el("p", { class: "help", id: helpId, text: help.filter(Boolean).join(" ") }), error);
    this.fields.set(path, { input, schema, error, row, labelText, label: labelOf(key) });
    return row;
  }

  renderArray(schema, path, parent, key) {
    const item = effective(schema.items, this.components);
    const columns = Object.entries(item.properties || {});
    const error = this.errorSlot(path);
    const body = el("tbody");
    const table = el("table", { class: "array-table" },
      el("caption", { class: "visually-hidden", text: labelOf(key) }),
      el("thead", {}, el("tr", {}, columns.map(([k, p]) => {
        const unit = unitOf(effective(p, this.components).description, k);
        return el("th", { scope: "col", text: `${labelOf(k)}${unit ? ` (${unit})` : ""}` });
      }), el("th", { scope: "col", text: "Remove" }))),
      body);
    const add = el("button", { type: "button", class: "secondary", text: `Add a ${labelOf(key).toLowerCase()} row`,
                               onclick: () => { this.addRow(path, {}); this.changed(path); } });
    const node = el("fieldset", { class: "group array", "data-path": path }, el("legend", { text: labelOf(key) }),
      el("p", { class: "group-help", text: schema.description || "" }), error, table, add);
    this.groups.set(path, { error, node });
    this.arrays.set(path, { item, columns, body });
    parent.append(node);
  }

  addRow(path, values) {
    const { columns, body } = this.arrays.get(path);
    const index = body.children.length;
    const row = el("tr", { "data-path": `${path}.${index}` });
    for (const [key, property] of columns) {
      const schema = effective(property, this.components);
      const cellPath = `${path}.${index}.${key}`;
      const id = idFor(cellPath);
      const unit = unitOf(schema.description, key);
      const error = this.errorSlot(cellPath);
      const input = el("input", { type: "number", step: "any", id, name: cellPath,
                                  "aria-label": `${labelOf(key)}${unit ? ` (${unit})` : ""}, row ${index + 1}`,
                                  "aria-describedby": error.id });
      if (values[key] !== undefined && values[key] !== null) input.value = values[key];
      input.addEventListener("input", () => this.changed(cellPath));
      this.fields.set(cellPath, { input, schema, error, row });
      row.append(el("td", {}, input, error));
    }
    row.append(el("td", {}, el("button", { type: "button", class: "icon", "aria-label": `Remove row ${index + 1}`, text: "×",
                                           onclick: () => this.removeRow(path, row) })));
    body.append(row);
  }

  removeRow(path, row) {
    const values = this.readArray(path).filter((_, i) => i !== [...row.parentNode.children].indexOf(row));
    this.setArray(path, values);
    this.changed(path);
  }

  setArray(path, values) {
    const { body } = this.arrays.get(path);
    for (const key of [...this.fields.keys()]) if (key.startsWith(`${path}.`)) this.fields.delete(key);
    body.replaceChildren();
    (values || []).forEach((v) => this.addRow(path, v));
  }

  readArray(path) {
    const { columns, body } = this.arrays.get(path);
    return [...body.children].map((_, index) => Object.fromEntries(columns.map(([key]) =>
      [key, this.read(`${path}.${index}.${key}`)])));
  }

  read(path) {
    const { input, schema } = this.fields.get(path);
    if (schema.type === "boolean") return input.checked;
    if (input.tagName === "SELECT") return input.value;
    const text = input.value.trim();
    if (schema.type === "number" || schema.type === "integer") {
      if (text === "") return schema.nullable ? null : (input.validity.badInput ? "not a number" : null);
      return Number(text);
    }
    return text === "" && schema.nullable ? null : text;
  }

  write(path, value) {
    const { input, schema } = this.fields.get(path);
    if (schema.type === "boolean") input.checked = Boolean(value);
    else input.value = value === null || value === undefined ? "" : String(value);
  }

  // The spec as JSON, in the schema's shape.
  collect(schema = this.schema, path = "spec") {
    const s = effective(schema, this.components);
    const out = {};
    for (const [key, property] of Object.entries(s.properties || {})) {
      const child = effective(property, this.components);
      const childPath = `${path}.${key}`;
      if (child.type === "object" && child.properties) out[key] = this.collect(property, childPath);
      else if (this.arrays.has(childPath)) out[key] = this.readArray(childPath);
      else if (this.fields.has(childPath) && !this.fields.get(childPath).row.hidden) out[key] = this.read(childPath);
    }
    return out;
  }

  // Show the fields of the chosen test only (a hidden field is left out of the spec, so
  // the test's default applies), with the test's names for the geometry, and hold the
  // values a test fixes (GET /api/tests): its tied fields (the disc's height is its
  // diameter), its requirements (tension glues its plates), the methods it cannot use.
  applyTest() {
    const test = this.fields.has("spec.loading.test") ? this.read("spec.loading.test") : "compression";
    const rules = TEST_RULES[test] || { defaults: [], requirements: [], implicit: true };
    for (const [path, tests] of Object.entries(TEST_FIELDS)) {
      const field = this.fields.get(`spec.${path}`);
      if (field) field.row.hidden = !tests.includes(test);
    }
    for (const [path, field] of this.fields) {
      if (!field.labelText) continue;
      const names = FIELD_LABELS[test] || {};
      field.labelText.textContent = names[path.replace(/^spec\./, "")] || field.label;
    }
    const values = (paths) => Object.fromEntries(paths.map((path) => {
      const field = this.fields.get(`spec.${path}`);
      return [path, field ? field.input.value : undefined];
    }));
    for (const [name, other] of Object.entries(TEST_RULES)) {
      for (const rule of other.defaults.filter((r) => r.tied)) {
        const field = this.fields.get(`spec.${rule.field}`), source = this.fields.get(`spec.${rule.source}`);
        if (!field || !source) continue;
        const tied = name === test;
        if (tied) {
          field.input.readOnly = true;
          field.input.value = rule.factor === 1 && rule.divisor === 1 ? source.input.value
            : String(derivedValue(rule, values([rule.source])));
        } else if (!rules.defaults.some((r) => r.tied && r.field === rule.field)) {
          field.input.readOnly = false;
        }
      }
    }
    const required = new Map(rules.requirements.map((r) => [r.field, r.value]));
    for (const path of new Set(Object.values(TEST_RULES).flatMap((r) => r.requirements.map((q) => q.field)))) {
      const field = this.fields.get(`spec.${path}`);
      if (!field) continue;
      if (required.has(path) && !field.input.disabled) {
        field.held = field.input.value;
        field.input.value = required.get(path);
        field.input.disabled = true;
      } else if (!required.has(path) && field.input.disabled) {
        field.input.disabled = false;
        if (field.held) field.input.value = field.held;
      }
    }
    const method = this.fields.get("spec.solver.method");
    if (method) {
      const implicit = [...method.input.options].find((o) => o.value === "implicit");
      if (implicit) implicit.disabled = !rules.implicit;
      if (!rules.implicit && method.input.value === "implicit") method.input.value = "auto";
    }
    // The test's defaults as placeholders of its empty fields.
    const sizes = values(["geometry.width_mm", "geometry.height_mm"]);
    for (const path of Object.keys(TEST_FIELDS)) {
      const field = this.fields.get(`spec.${path}`);
      if (!field || !("placeholder" in field.input)) continue;
      const rule = rules.defaults.find((r) => r.field === path);
      const value = rule ? Number(derivedValue(rule, sizes)) : NaN;
      field.input.placeholder = Number.isFinite(value) ? `${number(value)} by default` : "the test's default";
    }
    return test;
  }

  // Label 'auto' with the method it runs for the spec as it stands, as the server's
  // preview resolved it (null: not known, e.g. while the spec is invalid).
  showAutoMethod(method) {
    const field = this.fields.get("spec.solver.method");
    const auto = field && [...field.input.options].find((o) => o.value === "auto");
    if (auto) auto.textContent = method ? `auto: ${method} for this spec` : OPTION_LABELS["spec.solver.method"].auto;
  }

  // Fill every field from a (partial) spec; missing values take the schema defaults.
  fill(spec) {
    const defaults = defaultsOf(this.schema, this.components);
    const merged = deepMerge(defaults, spec || {});
    const walk = (schema, path, value) => {
      const s = effective(schema, this.components);
      for (const [key, property] of Object.entries(s.properties || {})) {
        const child = effective(property, this.components);
        const childPath = `${path}.${key}`;
        const v = value ? value[key] : undefined;
        if (child.type === "object" && child.properties) walk(property, childPath, v);
        else if (this.arrays.has(childPath)) this.setArray(childPath, v);
        else if (this.fields.has(childPath)) this.write(childPath, v);
      }
    };
    walk(this.schema, "spec", merged);
    this.clearErrors();
    this.onChange();
  }

  changed(path) {
    const target = this.fields.get(path) || this.groups.get(path);
    if (target) this.setError(path, null);
    this.onChange();
  }

  clearErrors() {
    for (const path of [...this.fields.keys(), ...this.groups.keys()]) this.setError(path, null);
  }

  setError(path, message) {
    const target = this.fields.get(path) || this.groups.get(path);
    if (!target) return;
    target.error.hidden = !message;
    target.error.textContent = message || "";
    if (target.input) {
      if (message) target.input.setAttribute("aria-invalid", "true");
      else target.input.removeAttribute("aria-invalid");
    }
    const holder = target.row || target.node;
    if (holder) holder.classList.toggle("has-error", Boolean(message));
  }

  // FastAPI 422 detail -> messages next to the fields (the nearest known ancestor for
  // object-level checks). Returns the messages that found no place.
  showErrors(detail, prefix = "body") {
    this.clearErrors();
    const unplaced = [];
    let first = null;
    const messages = new Map();
    for (const item of detail) {
      const loc = (item.loc || []).slice(item.loc && item.loc[0] === prefix ? 1 : 0).map(String);
      const message = String(item.msg || "invalid"); // the API strips pydantic's "Value error, "
      let path = loc.join(".");
      while (path && !this.fields.has(path) && !this.groups.has(path)) path = path.split(".").slice(0, -1).join(".");
      if (!path) { unplaced.push({ loc, message }); continue; }
      messages.set(path, messages.has(path) ? `${messages.get(path)}; ${message}` : message);
    }
    for (const [path, message] of messages) {
      this.setError(path, message);
      const target = this.fields.get(path) || this.groups.get(path);
      if (!first) first = target;
    }
    if (first) {
      (first.input || first.node).scrollIntoView({ block: "center" });
      if (first.input) first.input.focus({ preventScroll: true });
    }
    return unplaced;
  }
}

// Option names of the selects where the bare value says too little.
const OPTION_LABELS = {
  "spec.loading.test": TEST_LABELS,
  // 'auto' is relabelled with the method it resolves to (SpecForm.showAutoMethod).
  "spec.solver.method": { auto: "auto (implicit for the modulus, rate for compression, tension and splitting, explicit otherwise)",
                          implicit: "implicit (Newton)", explicit: "explicit (dynamic relaxation)" },
};

function deepMerge(base, override) {
  if (Array.isArray(override) || typeof override !== "object" || override === null) return override === undefined ? base : override;
  const out = { ...(typeof base === "object" && base && !Array.isArray(base) ? base : {}) };
  for (const [k, v] of Object.entries(override)) out[k] = deepMerge(out[k], v);
  return out;
}

export async function mount(container, { params }) {
  container.append(el("h1", { text: "New simulation" }));
  const loaded = await loadSchema(container);
  if (!loaded) return;
  const components = loaded.openapi.components.schemas;
  const form = new SpecForm(components);
  const studySeeds = components.StudyCreate && components.StudyCreate.properties.seeds;
  // The page's controls, filled in by the panels that make them.
  const ui = { maxSeeds: (studySeeds && studySeeds.maxItems) || 40 };
  // Built in this order: the run panel's error slots take their ids before the spec's fields.
  const htmlForm = el("form", { class: "spec-form", novalidate: true, "aria-label": "Specimen specification" },
    startPanel(ui, loaded.presets),
    runPanel(ui, form, components.RunCreate.properties),
    form.render(),
    actionsPanel(ui));
  container.append(el("div", { class: "form-layout" }, htmlForm, sketchPanel(ui)));
  ui.showTop = (message) => {
    ui.topError.hidden = !message;
    ui.topError.textContent = message || "";
  };
  form.onChange = () => specChanged(ui, form, container);
  ui.presetSelect.addEventListener("change", () => loadPreset(form, ui.presetSelect.value).catch((e) => ui.showTop(errorText(e))));
  ui.runSeeds.addEventListener("input", () => updateSubmitLabel(ui));
  htmlForm.addEventListener("submit", (event) => {
    event.preventDefault();
    return submitSpec(ui, form);
  });
  await fillInitially(ui, form, params);
}

// The OpenAPI document and the presets, or null (said on the page) if they did not load
// or the page was left meanwhile.
async function loadSchema(container) {
  const status = el("p", { class: "status-line", role: "status", text: "Loading the specimen schema …" });
  container.append(status);
  let loaded;
  try {
    const [openapi, presets] = await Promise.all([api.openapi(), api.presets()]);
    loaded = { openapi, presets };
  } catch (error) {
    status.textContent = `Could not load the schema: ${errorText(error)}`;
    status.classList.add("error");
    return null;
  }
  if (!container.isConnected) return null;
  status.textContent = "";
  return loaded;
}

// "Start from": the presets, grouped by their test.
function startPanel(ui, presets) {
  const presetTests = [...TESTS, ...new Set(presets.data.map((p) => p.test).filter((t) => !TESTS.includes(t)))];
  ui.presetSelect = el("select", { id: "preset", name: "preset" },
    el("option", { value: "", text: "Blank (schema defaults)" }),
    presetTests.map((test) => {
      const group = presets.data.filter((p) => (p.test || "compression") === test);
      return group.length ? el("optgroup", { label: testLabel(test) }, group.map((p) =>
        el("option", { value: p.name, "data-test": p.test,
                       text: `${p.name} (${p.test}): ${number(p.width_mm)} × ${number(p.height_mm)} mm — ${p.description}` }))) : null;
    }));
  return el("fieldset", { class: "group start" }, el("legend", { text: "Start from" }),
    el("div", { class: "field" }, el("label", { for: "preset", text: "Preset" }), ui.presetSelect,
      el("p", { class: "help", text: "The paper's specimens C1–C5 (Table 2) and the lab's other tests (direct tension, " +
                                     "splitting, notched bending, biaxial). Choosing one fills every field below." })));
}

// "Run": its name, tags and seed count, registered as fields of the form so that the
// API's messages about them land next to them.
function runPanel(ui, form, runCreate) {
  ui.runName = el("input", { type: "text", id: "run-name", name: "name", maxlength: 200, placeholder: "the spec's name",
                             "aria-describedby": "run-name-help" });
  ui.runTags = el("input", { type: "text", id: "run-tags", name: "tags", placeholder: "study-a, aspect ratio",
                             "aria-describedby": "run-tags-help" });
  // More than one seed makes the submission a seed study (POST /api/studies, kind seeds).
  ui.runSeeds = el("input", { type: "number", id: "run-seeds", name: "seeds", min: 1, max: ui.maxSeeds, step: 1,
                              value: 1, "aria-describedby": "run-seeds-help" });
  const seedsError = form.errorSlot("seeds");
  const nameError = form.errorSlot("name");
  const tagsError = form.errorSlot("tags");
  form.fields.set("name", { input: ui.runName, schema: { type: "string" }, error: nameError });
  form.fields.set("tags", { input: ui.runTags, schema: { type: "string" }, error: tagsError });
  form.fields.set("seeds", { input: ui.runSeeds, schema: { type: "integer" }, error: seedsError });
  return el("fieldset", { class: "group" }, el("legend", { text: "Run" }),
    el("div", { class: "field" }, el("label", { for: "run-name", text: "Run name" }), ui.runName,
      el("p", { class: "help", id: "run-name-help", text: runCreate.name.description }), nameError),
    el("div", { class: "field" }, el("label", { for: "run-tags", text: "Tags" }), ui.runTags,
      el("p", { class: "help", id: "run-tags-help", text: `Comma-separated. ${runCreate.tags.description}` }), tagsError),
    el("div", { class: "field" }, el("label", { for: "run-seeds", text: "Repeat over seeds" }), ui.runSeeds,
      el("p", { class: "help", id: "run-seeds-help",
                text: `1: one run. N > 1: a seed study of N runs, the geometry seed S to S + N − 1 (other aggregate layouts), ` +
                      `with the mean and scatter of the results on the study's page (at most ${ui.maxSeeds}; its runs are tagged study:<id>).` }),
      seedsError));
}

// The form's end: the message about the whole submission, the submit button and what the
// server makes of the spec as it stands (POST /api/simulations/preview).
function actionsPanel(ui) {
  ui.topError = el("div", { class: "form-error", role: "alert", hidden: true, id: "form-error" });
  ui.submit = el("button", { type: "submit", class: "primary", id: "submit", text: "Submit simulation" });
  ui.previewNote = el("p", { class: "status-line", id: "preview", "aria-live": "polite" });
  return [ui.topError, el("div", { class: "actions" }, ui.submit, ui.previewNote)];
}

function sketchPanel(ui) {
  ui.sketch = el("div", { class: "sketch", id: "sketch" });
  ui.sketchNote = el("p", { class: "sketch-caption", id: "sketch-caption" });
  return el("aside", { class: "sketch-panel", "aria-label": "Geometry sketch" },
    el("h2", { text: "Geometry (to scale)" }), ui.sketch, ui.sketchNote);
}

// Any change: the test's fields, the sketch and its caption, then the server's preview.
function specChanged(ui, form, container) {
  form.applyTest();
  const spec = form.collect();
  const info = drawSketch(ui.sketch, spec);
  const parts = [];
  if (info.valid) {
    if (info.cells) parts.push(`about ${info.cells.toLocaleString()} cells of ${number(info.cell)} mm`);
    parts.push(info.largest ? `largest aggregate Ø ${number(info.largest)} mm` : "no aggregates");
    if (info.tooLarge) parts.push("the largest aggregate does not fit the smaller side");
  }
  ui.sketchNote.textContent = parts.join(" · ");
  ui.sketchNote.classList.toggle("warning", Boolean(info.tooLarge));
  schedulePreview(ui, form, container, spec);
}

// Ask the server what a submission would do, a moment after the last change; only the
// answer to the latest spec is shown.
function schedulePreview(ui, form, container, spec) {
  clearTimeout(ui.previewTimer);
  const seq = ui.previewSeq = (ui.previewSeq || 0) + 1;
  ui.previewTimer = setTimeout(async () => {
    let answer = null;
    try { answer = await api.preview({ spec }); } catch (error) { answer = { error }; }
    if (seq !== ui.previewSeq || !container.isConnected) return;
    showPreview(ui, form, answer);
  }, 250);
}

function showPreview(ui, form, answer) {
  form.showAutoMethod(answer.error ? null : answer.solution_method);
  const { previewNote } = ui;
  if (answer.error) {
    // an invalid spec mid-edit: the first reason here, each on its field once submitted
    const { error } = answer;
    const first = error instanceof ApiError && error.status === 422 && Array.isArray(error.detail)
      ? error.detail[0] : null;
    previewNote.classList.toggle("warning", Boolean(first));
    const where = first ? (first.loc || []).filter((part) => part !== "body" && part !== "spec").join(".") : "";
    previewNote.textContent = first ? `Not valid yet: ${where ? `${where}: ` : ""}${first.msg}` : "";
    return;
  }
  // The typical time comes from the archive's similar runs; the service's own estimate
  // is deliberately pessimistic (a timeout, not a forecast) and is not shown.
  const parts = [`${answer.solution_method} method`, `about ${answer.estimated_cells.toLocaleString()} cells`];
  if (answer.forecast_seconds !== null && answer.forecast_seconds !== undefined) {
    const runs = answer.forecast_runs === 1 ? "1 similar archived run" : `${answer.forecast_runs} similar archived runs`;
    const typical = answer.forecast_seconds < 1 ? "under a second" : duration(answer.forecast_seconds);
    parts.push(`typically ${typical} here (from ${runs})`);
  }
  if (answer.archived_run) parts.push("an identical run is archived: submitting returns it at once");
  if (answer.refused) parts.push(`refused: ${answer.refused}`);
  previewNote.classList.toggle("warning", Boolean(answer.refused));
  previewNote.textContent = parts.join(" · ");
}

async function loadPreset(form, name) {
  if (!name) { form.fill({}); return; }
  const preset = await api.preset(name);
  form.fill(preset.spec);
}

function seedCount(ui) {
  const n = Number(ui.runSeeds.value);
  return Number.isInteger(n) && n >= 1 ? n : NaN;
}

function updateSubmitLabel(ui) {
  const n = seedCount(ui);
  const study = n > 1;
  ui.runTags.disabled = study;   // a study tags its runs itself
  ui.submit.textContent = study ? `Submit seed study (${n} runs)` : "Submit simulation";
}

// One run, or with more than one seed a seed study; on success, its page.
async function submitSpec(ui, form) {
  ui.showTop("");
  const n = seedCount(ui);
  if (!(n >= 1 && n <= ui.maxSeeds)) {
    form.clearErrors();
    form.setError("seeds", `A whole number from 1 to ${ui.maxSeeds}.`);
    ui.showTop("The submission was not sent: 1 problem marked below.");
    return;
  }
  const body = { spec: form.collect() };
  if (ui.runName.value.trim()) body.name = ui.runName.value.trim();
  const tags = ui.runTags.value.split(",").map((t) => t.trim()).filter(Boolean);
  if (tags.length && n === 1) body.tags = tags;
  ui.submit.disabled = true;
  ui.submit.textContent = "Submitting …";
  try {
    if (n > 1) {
      const first = Number((body.spec.geometry || {}).seed) || 0;
      const study = await api.submitStudy({ kind: "seeds", spec: body.spec, name: body.name,
                                            seeds: Array.from({ length: n }, (_, i) => first + i) });
      location.hash = `#/study/${study.id}`;
      return;
    }
    const answer = await api.submit(body);
    location.hash = `#/run/${answer.id}${answer.cached ? "?cached=1" : ""}`;
  } catch (error) {
    showSubmitError(ui, form, error);
  } finally {
    ui.submit.disabled = false;
    updateSubmitLabel(ui);
  }
}

// A 422: each message on its field, the count (and the messages that found no field) on top.
function showSubmitError(ui, form, error) {
  if (error instanceof ApiError && error.status === 422 && Array.isArray(error.detail)) {
    const unplaced = form.showErrors(error.detail);
    const count = error.detail.length;
    ui.showTop(`The specimen was not accepted: ${count} problem${count > 1 ? "s" : ""} marked below.` +
               (unplaced.length ? ` ${unplaced.map((u) => `${u.loc.join(".")}: ${u.message}`).join("; ")}` : ""));
  } else {
    ui.showTop(`Submission failed: ${errorText(error)}`);
  }
}

// The form's first values: a past run's spec (#/new?from=<id>), a preset (?preset=C3) or
// the defaults.
async function fillInitially(ui, form, params) {
  const fromRun = params.get("from");
  const presetName = params.get("preset");
  try {
    if (fromRun) {
      const run = await api.run(fromRun);
      form.fill(run.spec);
      ui.runName.value = run.name ? `${run.name} (copy)` : "";
    } else if (presetName) {
      ui.presetSelect.value = presetName.toUpperCase();
      await loadPreset(form, ui.presetSelect.value);
    } else {
      form.fill({});
    }
  } catch (error) {
    ui.showTop(errorText(error));
    form.fill({});
  }
}
