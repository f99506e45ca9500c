// Reading the SpecimenSpec JSON schema from the backend's OpenAPI document: $ref
// resolution, nullable fields, labels and units. The form is generated from it, so a
// field added to SpecimenSpec appears in the form without touching the frontend.

const UNITS = ["mm", "MPa", "-", "deg", "kg/m³", "%", "s", "rad", "N", "N/mm", "GPa"];
const NAME_UNIT_SUFFIXES = ["mm", "mpa", "deg", "kg", "m3", "pct"];

export function resolve(schema, components) {
  if (schema && schema.$ref) {
    const name = schema.$ref.split("/").pop();
    return { ...components[name], ...withoutRef(schema), __name: name };
  }
  return schema;
}

function withoutRef(schema) {
  const { $ref, ...rest } = schema;
  return rest;
}

// {type: "number"} for {anyOf: [{type: "number", ...}, {type: "null"}]}, with nullable.
export function effective(schema, components) {
  let s = resolve(schema, components);
  let nullable = false;
  if (s.anyOf) {
    const options = s.anyOf.filter((o) => o.type !== "null");
    nullable = options.length < s.anyOf.length;
    s = { ...resolve(options[0], components), ...withoutKeys(s, ["anyOf"]) };
  }
  return { ...s, nullable };
}

function withoutKeys(object, keys) {
  const copy = { ...object };
  keys.forEach((k) => delete copy[k]);
  return copy;
}

const SUFFIX_UNITS = { mm: "mm", mpa: "MPa", deg: "deg", kg_m3: "kg/m³", rad: "rad", s: "s" };

// The unit of a field: "(mm)" or "(MPa, steel 210 GPa)" in its description, else the
// name's suffix (width_mm -> mm).
export function unitOf(description = "", key = "") {
  const matches = [...description.matchAll(/\(([^()]{1,40})\)/g)].map((m) => m[1].split(",")[0].trim());
  const found = matches.find((m) => UNITS.includes(m));
  if (found) return found;
  const suffix = Object.keys(SUFFIX_UNITS).find((u) => key.endsWith(`_${u}`));
  return suffix ? SUFFIX_UNITS[suffix] : "";
}

export function labelOf(key) {
  const words = key.split("_");
  while (words.length > 1 && NAME_UNIT_SUFFIXES.includes(words[words.length - 1])) words.pop();
  const text = words.join(" ").replace(/^n /, "number of ");
  return text.charAt(0).toUpperCase() + text.slice(1);
}

// Bounds as text for the help line: "> 0, ≤ 10000".
export function boundsOf(schema) {
  const parts = [];
  if (schema.exclusiveMinimum !== undefined) parts.push(`> ${schema.exclusiveMinimum}`);
  if (schema.minimum !== undefined) parts.push(`≥ ${schema.minimum}`);
  if (schema.exclusiveMaximum !== undefined) parts.push(`< ${schema.exclusiveMaximum}`);
  if (schema.maximum !== undefined) parts.push(`≤ ${schema.maximum}`);
  return parts.join(", ");
}

export function defaultsOf(schema, components) {
  const s = effective(schema, components);
  if (s.type === "object" && s.properties) {
    const out = {};
    for (const [key, property] of Object.entries(s.properties)) {
      const value = defaultsOf(property, components);
      if (value !== undefined) out[key] = value;
    }
    return out;
  }
  return s.default;
}
