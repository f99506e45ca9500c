// Studies page (#/studies?kind=&offset=): the archive's parameter studies, newest first,
// with how many of their runs have finished; each opens its study page. "New study: lab
// tests of one material" opens the lab study's form (lab_form.js).

import { api } from "./api.js";
import { date, el, errorText } from "./format.js";
import { labStudyForm } from "./lab_form.js";

const PAGE_SIZE = 50;
const KINDS = ["", "seeds", "sweep", "convergence", "lab"];

export async function mount(container, { params }) {
  const state = { kind: params.get("kind") || "", offset: Number(params.get("offset")) || 0 };
  const kind = el("select", { id: "studies-kind" },
    KINDS.map((k) => el("option", { value: k, text: k || "all kinds" })));
  kind.value = state.kind;
  const message = el("p", { class: "status-line", role: "status", id: "studies-message", text: "Loading …" });
  const tbody = el("tbody");
  const pager = el("div", { class: "pager" });
  const newLab = el("details", { id: "new-lab-study", open: params.get("new") === "lab" },
    el("summary", { text: "New study: lab tests of one material" }),
    el("p", { class: "help", text: "Compression, tension, splitting, bending (and biaxial) tests of the same mix, each on its preset, " +
                                   "shown side by side with their results and the validation table." }));
  let formShown = false;
  const openLab = () => { if (newLab.open && !formShown) { formShown = true; showLabForm(newLab); } };
  newLab.addEventListener("toggle", openLab);
  openLab();
  container.append(
    el("h1", { text: "Studies" }),
    el("p", { text: "Parameter studies (POST /api/studies, “Repeat over seeds” on New simulation, or the lab tests of one material below): each point is an archived run tagged study:<id>." }),
    newLab,
    el("div", { class: "filters" }, el("label", { for: "studies-kind", text: "Kind" }), kind),
    message,
    el("table", { class: "runs-table", id: "studies-table" },
      el("thead", {}, el("tr", {}, ["Study", "Kind", "Runs finished", "Created"].map((t) => el("th", { scope: "col", text: t })))),
      tbody),
    pager);

  kind.addEventListener("change", () => {
    location.hash = `#/studies${kind.value ? `?kind=${encodeURIComponent(kind.value)}` : ""}`;
  });

  let page;
  try {
    page = await api.studies({ kind: state.kind, limit: PAGE_SIZE, offset: state.offset });
  } catch (error) {
    message.textContent = `Could not load the studies: ${errorText(error)}`;
    message.classList.add("error");
    return;
  }
  if (!container.isConnected) return;
  message.textContent = page.count ? `${page.count} stud${page.count === 1 ? "y" : "ies"}` : "No studies yet.";
  tbody.replaceChildren(...page.data.map((study) => el("tr", { "data-id": study.id },
    el("td", {}, el("a", { href: `#/study/${study.id}`, text: study.name || `${study.kind} ${study.id.slice(0, 8)}` })),
    el("td", { text: study.kind }),
    el("td", { class: "num", text: `${study.finished} of ${study.count}` }),
    el("td", { text: date(study.created_at) }))));
  const link = (offset, text, disabled) => disabled ? el("span", { class: "muted", text })
    : el("a", { href: `#/studies?${new URLSearchParams({ ...(state.kind ? { kind: state.kind } : {}), offset })}`, text });
  pager.replaceChildren(
    link(Math.max(0, state.offset - PAGE_SIZE), "Previous page", state.offset === 0),
    " ",
    link(state.offset + PAGE_SIZE, "Next page", state.offset + PAGE_SIZE >= page.count));
}

// The form needs the OpenAPI schema (its fields' defaults and bounds): loaded when opened.
async function showLabForm(holder) {
  const status = el("p", { class: "status-line", role: "status", text: "Loading the form …" });
  holder.append(status);
  try {
    const openapi = await api.openapi();
    status.replaceWith(labStudyForm(openapi.components.schemas));
  } catch (error) {
    status.textContent = `Could not load the form: ${errorText(error)}`;
    status.classList.add("error");
  }
}
