// The single-page planner: builds a v1 plan request from the form and the
// arm editor (arm.js), asks the service for every method's plan and the four
// figures, and shows them; the robustness panel runs a Monte Carlo study of
// the same request (the calibration panel is calibration.js). Same-origin
// requests only; no libraries. Any failure is written into #errors (and the
// status line of what failed turns to "error"), which is what the browser
// test reads instead of the console.
"use strict";

const KINDS = ["path", "timeseries", "tension", "potential"];
const METHODS = ["shaped", "conventional", "tracking"];
// Fields read by one method only: the API refuses them with the others.
const OWN_FIELDS = { k_e: "conventional", command_dt: "tracking", terminal: "tracking" };
let scenarios = {};
let last = null;

function showError(message, id = "status") {
  const li = document.createElement("li");
  li.textContent = message;
  $("errors").appendChild(li);
  setStatus("error", id === "status" ? "Failed: see below." : "Failed: see the errors above.", id);
}

window.addEventListener("error", (ev) => showError("script error: " + ev.message));
window.addEventListener("unhandledrejection", (ev) =>
  showError("unhandled: " + ((ev.reason && ev.reason.message) || ev.reason)));

// A failed response carries {"error": {"code", "field", "message"}}.
async function failure(path, res) {
  let detail = res.status + " " + res.statusText;
  try {
    const body = await res.json();
    const e = body.error;
    detail = res.status + " " + e.code + (e.field ? " (" + e.field + ")" : "") + ": " + e.message;
  } catch (_) {
    // Not JSON: keep the status line.
  }
  return new Error(path + ": " + detail);
}

async function getJson(path) {
  const res = await fetch(path, { headers: { accept: "application/json" } });
  if (!res.ok) throw await failure(path, res);
  return res.json();
}

async function post(path, body, accept) {
  const res = await fetch(path, {
    method: "POST",
    headers: { "content-type": "application/json", accept: accept },
    body: JSON.stringify(body),
  });
  if (!res.ok) throw await failure(path, res);
  return accept === "application/json" ? res.json() : res.text();
}

function number(id) {
  const v = $(id).valueAsNumber;
  if (!Number.isFinite(v)) throw new Error($(id).closest("label").textContent.trim() + " must be a number");
  return v;
}

// The form's start or goal point, or null while either coordinate is not a
// number.
function point(which) {
  const p = [$(which + "-x").valueAsNumber, $(which + "-y").valueAsNumber];
  return p.every(Number.isFinite) ? p : null;
}

function fillForm(req) {
  $("start-x").value = req.start[0];
  $("start-y").value = req.start[1];
  $("goal-x").value = req.goal[0];
  $("goal-y").value = req.goal[1];
  $("arrival-time").value = req.arrival_time ?? 0.5;
  $("samples").value = req.samples ?? 4;
  const vmax = req.v_max ?? 500;
  $("v-max").value = Array.isArray(vmax) ? Math.min(...vmax) : vmax;
  const vmin = req.v_min ?? 0;
  $("v-min").value = Array.isArray(vmin) ? Math.max(...vmin) : vmin;
  const k = req.min_stiffness === undefined ? 0.5 : req.min_stiffness;
  $("min-stiffness").value = k === null ? "" : k;
  $("method").value = req.method ?? "shaped";
  $("solver").value = req.solver ?? "socp";
  $("path").value = req.path ?? "cubic";
  $("command-dt").value = req.command_dt ?? "";
  showMethodFields();
}

// The command step is the tracking method's alone; hidden, it is also
// disabled, so that a value left in it cannot block the form's validation.
function showMethodFields() {
  const other = $("method").value !== "tracking";
  $("tracking-fields").hidden = other;
  $("command-dt").disabled = other;
  offerStudyMethods(METHODS);
}

// `req` asked of method `m`, without the fields only another method reads.
function forMethod(req, m) {
  const body = Object.assign({}, req, { method: m });
  for (const [field, owner] of Object.entries(OWN_FIELDS)) {
    if (owner !== m) delete body[field];
  }
  return body;
}

// The request: the chosen scenario's (keeping any fields the form does not
// show) with the form's values and the edited `arm` over it.
function readForm(arm = Arm.get()) {
  const base = scenarios[$("scenario").value] || {};
  const req = Object.assign({}, base, {
    arm: arm,
    start: [number("start-x"), number("start-y")],
    goal: [number("goal-x"), number("goal-y")],
    arrival_time: number("arrival-time"),
    samples: Math.round(number("samples")),
    v_max: number("v-max"),
    v_min: number("v-min"),
    // Empty: no stiffness floor, the paper's problem exactly.
    min_stiffness: $("min-stiffness").value === "" ? null : number("min-stiffness"),
    method: $("method").value,
    path: $("path").value,
    solver: $("solver").value,
  });
  // Empty: the default step.
  if ($("command-dt").value !== "") req.command_dt = number("command-dt");
  return forMethod(req, req.method);
}

function cell(tag, text, id, value) {
  const c = document.createElement(tag);
  c.textContent = text;
  if (id) c.id = id;
  if (value !== undefined) c.dataset.value = String(value);
  return c;
}

function fixed(v, digits) {
  return v === null || v === undefined ? "—" : Number(v).toFixed(digits);
}

// `v` times `factor`, or "—" when there is none.
function scaled(v, factor, digits) {
  return fixed(v === null || v === undefined ? v : v * factor, digits);
}

// A length in metres (or metres per mm) shown in millimetres.
function milli(v, digits) {
  return scaled(v, 1e3, digits);
}

// Each muscle's largest tension over a tracking command's instants.
function peaks(command) {
  return [0, 1, 2, 3, 4, 5].map((j) => Math.max(...command.tension.map((a) => a[j])));
}

function valueRow(label, values, idPrefix) {
  const tr = document.createElement("tr");
  tr.appendChild(cell("th", label));
  values.forEach((v, j) => tr.appendChild(cell("td", fixed(v, 2), idPrefix + "-" + j, v)));
  return tr;
}

function showValues(plans) {
  const body = $("values").tBodies[0];
  body.replaceChildren();
  for (const m of METHODS.filter((m) => plans[m])) {
    const p = plans[m];
    // A tracking plan's k_e and v are those of its terminal tension.
    const name = p.command ? m + " terminal" : m;
    body.appendChild(valueRow(name + " k_e", p.k_e, m + "-k_e"));
    body.appendChild(valueRow(name + " v [N]", p.tension, m + "-tension"));
    if (p.command) body.appendChild(valueRow(m + " α(t) peak [N]", peaks(p.command), m + "-peak"));
  }
  const mbody = $("metrics").tBodies[0];
  mbody.replaceChildren();
  for (const m of METHODS.filter((m) => plans[m])) {
    const p = plans[m];
    const k = p.metrics || {};
    const tr = document.createElement("tr");
    tr.appendChild(cell("th", m));
    tr.appendChild(cell("td", milli(k.max_deviation, 1), m + "-max-deviation", k.max_deviation));
    tr.appendChild(cell("td", fixed(k.settling_time, 2), m + "-settling-time", k.settling_time));
    tr.appendChild(cell("td", milli(k.final_error, 2), m + "-final-error", k.final_error));
    tr.appendChild(cell("td", fixed(p.optimizer.objective, 3), m + "-objective", p.optimizer.objective));
    tr.appendChild(cell("td", p.stability.stable ? "yes" : "no", m + "-stable", p.stability.stable));
    const drift = p.sensitivity ? p.sensitivity.drift_per_mm : null;
    tr.appendChild(cell("td", milli(drift, 1), m + "-drift", drift));
    // Tracking only; "—" for the constant tensions.
    tr.appendChild(cell("td", fixed(k.max_torque_residual, 3), m + "-max-torque-residual", k.max_torque_residual));
    tr.appendChild(cell("td", scaled(k.saturated_fraction, 100, 1), m + "-saturated-fraction", k.saturated_fraction));
    mbody.appendChild(tr);
  }
  $("results").hidden = false;
}

async function run() {
  $("errors").replaceChildren();
  $("download").disabled = true;
  let req;
  try {
    req = readForm();
  } catch (e) {
    showError(e.message);
    return;
  }
  setStatus("running", "Planning…");
  try {
    // The requested method must plan; the others are comparisons, shown
    // when they plan and explained when they do not (as the figures do).
    const plans = {};
    const outcomes = await Promise.allSettled(METHODS.map((m) =>
      post("/v1/plan", forMethod(req, m), "application/json")));
    outcomes.forEach((o, i) => {
      const m = METHODS[i];
      if (o.status === "fulfilled") {
        plans[m] = o.value;
      } else if (m === req.method) {
        throw o.reason;
      } else {
        showError(m + " method not shown: " + o.reason.message);
      }
    });
    showValues(plans);
    last = Object.assign({ request: req }, plans);
    $("download").disabled = false;
    setStatus("running", "Drawing…");
    await Promise.all(KINDS.map(async (kind) => {
      const svg = await post("/v1/plot/" + kind, req, "image/svg+xml");
      showFigure("plot-" + kind, svg);
    }));
    const planned = METHODS.filter((m) => plans[m]);
    offerStudyMethods(planned);
    setStatus("done", planned.length === METHODS.length
      ? "Done: all three methods planned, four figures drawn."
      : "Done: " + planned.join(", ") + " planned, four figures drawn (the others could not be planned: see above).");
  } catch (e) {
    showError(e.message);
  }
}

function showStudy(report) {
  const body = $("study-values").tBodies[0];
  body.replaceChildren();
  for (const m of METHODS.filter((m) => report.methods[m])) {
    const s = report.methods[m];
    const p = s.final_error || {};
    const id = (what) => "study-" + m + "-" + what;
    const tr = document.createElement("tr");
    tr.appendChild(cell("th", m));
    tr.appendChild(cell("td", milli(p.p50, 2), id("p50"), p.p50));
    tr.appendChild(cell("td", milli(p.p90, 2), id("p90"), p.p90));
    tr.appendChild(cell("td", milli(s.drift_per_mm, 1), id("drift"), s.drift_per_mm));
    tr.appendChild(cell("td", milli(s.final_error_rms_per_mm, 1), id("measured"), s.final_error_rms_per_mm));
    tr.appendChild(cell("td", fixed(s.convergence_rate * 100, 0) + " %", id("converged"), s.convergence_rate));
    tr.appendChild(cell("td", String(s.failed.length), id("failed"), s.failed.length));
    body.appendChild(tr);
  }
  $("robustness").hidden = false;
}

// The robustness panel: the form's request with a study of seeded random
// plants whose attachments err by σ, of the methods ticked (every method
// the plan shows, by default). One request, /v1/robustness?figure=true,
// answers the study's numbers and its figure, drawn from the same plants.
async function runStudy() {
  $("errors").replaceChildren();
  let body;
  try {
    body = Object.assign({}, readForm(), {
      robustness: {
        samples: Math.round(number("study-samples")),
        seed: Math.round(number("study-seed")),
        perturbation: { attachment: number("study-sigma") / 1000 },
        methods: studyMethods(),
      },
    });
  } catch (e) {
    showError(e.message, "study-status");
    return;
  }
  const n = body.robustness.samples;
  setStatus("running", "Simulating " + n + " plants per method…", "study-status");
  try {
    const study = await post("/v1/robustness?figure=true", body, "application/json");
    showStudy(study);
    showFigure("plot-robustness", study.figure);
    setStatus("done", "Done: " + n + " plants per method.", "study-status");
  } catch (e) {
    showError(e.message, "study-status");
  }
}

// The smallest text a figure may be shown at [CSS px].
const MIN_TEXT_PX = 10;

// Puts figure `svg` (SVG text) into the container with `id`, as wide as
// the container but never so narrow that its smallest text falls below
// MIN_TEXT_PX: a wider figure scrolls sideways instead of shrinking its
// text past reading.
function showFigure(id, svg) {
  const box = $(id);
  box.innerHTML = svg;
  const figure = box.querySelector("svg");
  if (!figure) return;
  const sizes = [...figure.querySelectorAll("text")]
    .filter((t) => t.textContent.trim() !== "")
    .map((t) => parseFloat(getComputedStyle(t).fontSize));
  const smallest = Math.min(...sizes.filter((s) => s > 0));
  if (Number.isFinite(smallest)) {
    // Whole pixels, rounded up: a layout rounded down would show the text
    // a fraction below MIN_TEXT_PX.
    figure.style.minWidth = Math.ceil((figure.width.baseVal.value * MIN_TEXT_PX) / smallest) + "px";
  }
}

// The robustness panel offers the methods the plan shows: a method that
// could not be planned cannot be studied. One offered again is ticked again.
// The form's own method is always studied (a study studies the request it
// is sent), so its box stays ticked.
function offerStudyMethods(planned) {
  const own = $("method").value;
  for (const box of $("study-methods").querySelectorAll("input")) {
    const shown = planned.includes(box.value);
    if (shown && box.disabled) box.checked = true;
    if (!shown) box.checked = false;
    if (box.value === own) box.checked = true;
    box.disabled = !shown || box.value === own;
  }
}

// The methods the robustness panel studies, in METHODS' order.
function studyMethods() {
  const chosen = [...$("study-methods").querySelectorAll("input:checked")].map((c) => c.value);
  if (chosen.length === 0) throw new Error("choose at least one method to study");
  return METHODS.filter((m) => chosen.includes(m));
}

function download() {
  if (last) saveJson(last, "musculoplan-plan.json");
}

async function init() {
  $("request").addEventListener("submit", (ev) => {
    ev.preventDefault();
    run();
  });
  $("download").addEventListener("click", download);
  $("method").addEventListener("change", showMethodFields);
  $("study").addEventListener("submit", (ev) => {
    ev.preventDefault();
    runStudy();
  });
  $("scenario").addEventListener("change", () => {
    const req = scenarios[$("scenario").value];
    if (req) fillForm(req);
    if (req && req.arm) Arm.set(req.arm);
    else Arm.refresh();
  });
  // The form moves the poses the arm is drawn at, and changes the request
  // its check plans.
  $("request").addEventListener("input", () => Arm.refresh());
  let defaults;
  try {
    [scenarios, defaults] = await Promise.all([getJson("/v1/scenarios"), getJson("/v1/defaults")]);
  } catch (e) {
    showError(e.message);
    return;
  }
  for (const name of Object.keys(scenarios)) {
    const o = document.createElement("option");
    o.value = name;
    o.textContent = name;
    $("scenario").appendChild(o);
  }
  // ?scenario=fig4 selects a preset and runs it at once (links, tests);
  // &method=, &path= and &command_dt= set those fields over the preset's,
  // &arm= is the editor's arm (arm.js), and with &robustness the study runs
  // after it.
  const params = new URLSearchParams(location.search);
  const wanted = params.get("scenario");
  const first = wanted && scenarios[wanted] ? wanted : "fig4";
  $("scenario").value = first in scenarios ? first : "";
  if (scenarios[first]) fillForm(scenarios[first]);
  for (const [param, id] of [["method", "method"], ["path", "path"], ["command_dt", "command-dt"]]) {
    if (params.has(param)) $(id).value = params.get(param);
  }
  showMethodFields();
  try {
    Arm.init(defaults, {
      // The cheapest plan of the form's request: the conventional tension,
      // not simulated. The server checks the arm as for any plan.
      request: (arm) => Object.assign(forMethod(readForm(arm), "conventional"), { simulate: false }),
      poses: () => ({ start: point("start"), goal: point("goal") }),
    });
  } catch (e) {
    showError(e.message);
  }
  if (wanted) {
    if (scenarios[wanted]) {
      await run();
      if (params.has("robustness")) await runStudy();
    } else {
      showError("no scenario `" + wanted + "`");
    }
  }
}

init();
