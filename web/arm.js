// The arm editor: the request's `arm` (two links, six muscles, the elbow
// branch) as a table and as JSON, two views of one state kept in step, and
// drawn at the form's start and goal poses as it changes. The page sends
// the state with every plan, study and calibration. The server checks it:
// a cheap plan of the form's request carries it, and the error object that
// comes back is shown next to the field it names; the page itself parses
// numbers and JSON, nothing more. The state lives in the page URL
// (`arm=`), and is saved to and loaded from JSON files.
"use strict";

const Arm = (() => {
  const LINK_KEYS = [["mass", "kg"], ["length", "m"], ["com", "m"], ["inertia", "kg m²"], ["viscosity", "N m s/rad"]];
  const ENDS = ["origin", "insertion"];
  const AXES = ["along", "perpendicular"];
  const BODIES = ["base", "link 1", "link 2"];
  const copy = (v) => (v === undefined ? v : JSON.parse(JSON.stringify(v)));
  // Equal as JSON values, whatever the order of their keys.
  const sorted = (_, v) => (v && typeof v === "object" && !Array.isArray(v)
    ? Object.fromEntries(Object.keys(v).sort().map((k) => [k, v[k]])) : v);
  const same = (a, b) => JSON.stringify(a, sorted) === JSON.stringify(b, sorted);

  let defaults = null;
  let state = null;
  // Inputs whose text is not a number (or JSON) yet: the state keeps its
  // last good value and requests are refused until they are fixed.
  const broken = new Map();
  // request(arm): the cheap plan that checks `arm`; poses(): the form's
  // start and goal points (either null when not a number).
  let hooks = null;
  let checks = 0;
  let timer = null;

  // `v[path[0]][path[1]]...`, or undefined where the path leaves the JSON.
  function valueAt(v, path) {
    for (const k of path) {
      if (v === null || typeof v !== "object") return undefined;
      v = v[k];
    }
    return v;
  }

  function pathOf(el) {
    return el.dataset.path.split(".").map((k) => (/^\d+$/.test(k) ? Number(k) : k));
  }

  // Sets the value at `path`; a top-level part the state lacks (or holds in
  // another shape) is first taken whole from the defaults, so that editing
  // one cell of it makes it explicit.
  function put(path, value) {
    if (state === null || typeof state !== "object" || Array.isArray(state)) state = {};
    const parent = () => valueAt(state, path.slice(0, -1));
    if (parent() === null || typeof parent() !== "object") state[path[0]] = copy(defaults[path[0]]);
    parent()[path[path.length - 1]] = value;
  }

  function input(path, label) {
    const el = document.createElement("input");
    el.type = "text";
    el.inputMode = "decimal";
    el.id = "arm-" + path.join("-");
    el.dataset.path = path.join(".");
    el.setAttribute("aria-label", label);
    el.addEventListener("input", () => edited(el));
    return el;
  }

  function cell(tag, child) {
    const c = document.createElement(tag);
    if (typeof child === "string") c.textContent = child;
    else if (child) c.appendChild(child);
    return c;
  }

  // Appends `tr` and, under it, its error line: where the server's (or the
  // parser's) message about any field under `path` is shown, and what
  // describes the row's inputs.
  function row(body, tr, path) {
    const c = cell("td");
    c.className = "arm-error";
    c.id = "arm-error-" + path.join("-");
    c.colSpan = tr.children.length;
    for (const el of tr.querySelectorAll("input")) el.setAttribute("aria-describedby", c.id);
    const line = document.createElement("tr");
    line.className = "arm-error-row";
    line.appendChild(c);
    body.append(tr, line);
  }

  function buildTables() {
    const links = $("arm-links").tBodies[0];
    defaults.links.forEach((_, i) => {
      const tr = document.createElement("tr");
      tr.appendChild(cell("th", "link " + (i + 1)));
      for (const [key, unit] of LINK_KEYS) {
        tr.appendChild(cell("td", input(["links", i, key], "link " + (i + 1) + " " + key + " [" + unit + "]")));
      }
      row(links, tr, ["links", i]);
    });
    const muscles = $("arm-muscles").tBodies[0];
    defaults.muscles.forEach((m, j) => {
      const tr = document.createElement("tr");
      tr.appendChild(cell("th", m.name));
      for (const end of ENDS) {
        const body = cell("td");
        body.id = "arm-body-" + j + "-" + end;
        tr.appendChild(body);
        AXES.forEach((axis, k) => {
          const label = m.name + " " + end + " " + axis + " [m]";
          tr.appendChild(cell("td", input(["muscles", j, end, "at", k], label)));
        });
      }
      row(muscles, tr, ["muscles", j]);
    });
  }

  // The table from the state; the element being typed into keeps its text.
  function showTable(source) {
    for (const el of document.querySelectorAll("#arm-editor input[data-path]")) {
      if (el === source) continue;
      const v = valueAt(state, pathOf(el));
      el.value = v === undefined ? "" : typeof v === "object" ? JSON.stringify(v) : String(v);
      el.placeholder = String(valueAt(defaults, pathOf(el)));
      broken.delete(el.dataset.path);
    }
    defaults.muscles.forEach((m, j) => {
      for (const end of ENDS) {
        const body = valueAt(state, ["muscles", j, end, "body"]) ?? m[end].body;
        $("arm-body-" + j + "-" + end).textContent = BODIES[body] ?? String(body);
      }
    });
    $("arm-elbow").value = typeof state === "object" && state && "elbow" in state ? state.elbow : "positive";
  }

  function showJson() {
    $("arm-json").value = JSON.stringify(state, null, 2);
    broken.delete("json");
  }

  // The world point of `p`, given in the frame of `body`, at joint angles
  // `t` (the planner's `Arrangement::endpoints`).
  function place(body, p, t, l1) {
    const rot = (phi) => [p[0] * Math.cos(phi) - p[1] * Math.sin(phi), p[0] * Math.sin(phi) + p[1] * Math.cos(phi)];
    if (body === 0) return p;
    if (body === 1) return rot(t[0]);
    const r = rot(t[0] + t[1]);
    return [l1 * Math.cos(t[0]) + r[0], l1 * Math.sin(t[0]) + r[1]];
  }

  // Joint angles reaching `x` on the state's elbow branch (the closed form
  // the planner uses; a point out of reach stretches the arm towards it).
  function inverse(x, l1, l2, negative) {
    const c2 = Math.min(1, Math.max(-1, (x[0] * x[0] + x[1] * x[1] - l1 * l1 - l2 * l2) / (2 * l1 * l2)));
    const t2 = negative ? -Math.acos(c2) : Math.acos(c2);
    return [Math.atan2(x[1], x[0]) - Math.atan2(l2 * Math.sin(t2), l1 + l2 * Math.cos(t2)), t2];
  }

  function svg(tag, attrs, parent) {
    // The figure's own namespace (SVG's), so no URL needs spelling here.
    const el = document.createElementNS($("arm-figure").namespaceURI, tag);
    for (const [k, v] of Object.entries(attrs)) el.setAttribute(k, v);
    parent.appendChild(el);
    return el;
  }

  // SVG user units are millimetres, y up: a point (x, y) [m] is drawn at
  // (1000 x, −1000 y), so moving an attachment by 1 mm moves it 1 unit.
  const mm = (v) => (1000 * v).toFixed(2);
  const num = (v) => (typeof v === "number" && Number.isFinite(v) ? v : NaN);

  function draw() {
    const fig = $("arm-figure");
    fig.replaceChildren();
    const l1 = num(valueAt(state, ["links", 0, "length"]) ?? defaults.links[0].length);
    const l2 = num(valueAt(state, ["links", 1, "length"]) ?? defaults.links[1].length);
    if (!(l1 > 0 && l2 > 0)) return;
    svg("rect", { class: "arm-base", x: -150, y: 0, width: 300, height: 8 }, fig);
    // Everything drawn, for the view box: the base, then every joint and
    // attachment point.
    const drawn = [[-0.15, 0], [0.15, -0.008]];
    const negative = valueAt(state, ["elbow"]) === "negative";
    const poses = hooks.poses();
    for (const pose of ["start", "goal"]) {
      if (!poses[pose]) continue;
      const t = inverse(poses[pose], l1, l2, negative);
      const g = svg("g", { class: "arm-pose", "data-pose": pose }, fig);
      const elbow = [l1 * Math.cos(t[0]), l1 * Math.sin(t[0])];
      const hand = place(2, [l2, 0], t, l1);
      drawn.push(elbow, hand);
      svg("polyline", { class: "arm-link", points: [[0, 0], elbow, hand].map((p) => mm(p[0]) + "," + mm(-p[1])).join(" ") }, g);
      defaults.muscles.forEach((m, j) => {
        const ends = ENDS.map((end) => {
          const body = valueAt(state, ["muscles", j, end, "body"]) ?? m[end].body;
          const given = valueAt(state, ["muscles", j, end, "at"]) ?? m[end].at;
          const p = [0, 1].map((k) => num(valueAt(given, [k])));
          return [0, 1, 2].includes(body) ? place(body, p, t, l1) : [NaN, NaN];
        });
        if (!ends.flat().every(Number.isFinite)) return;
        drawn.push(...ends);
        const name = valueAt(state, ["muscles", j, "name"]) ?? m.name;
        const line = svg("line", { class: "arm-muscle", id: "arm-" + pose + "-m" + (j + 1),
          x1: mm(ends[0][0]), y1: mm(-ends[0][1]), x2: mm(ends[1][0]), y2: mm(-ends[1][1]) }, g);
        svg("title", {}, line).textContent = name;
        ends.forEach((p, k) => {
          const dot = svg("circle", { class: "arm-point", id: "arm-" + pose + "-m" + (j + 1) + "-" + ENDS[k],
            cx: mm(p[0]), cy: mm(-p[1]), r: 5 }, g);
          svg("title", {}, dot).textContent = name + " " + ENDS[k];
        });
      });
    }
    // 20 mm around it all, on a 50 mm grid so that small edits keep the
    // scale.
    const edge = (i, f, pad) => Math[f === "min" ? "floor" : "ceil"](20 * (Math[f](...drawn.map((p) => p[i])) + pad)) * 50;
    const [x0, x1, y0, y1] = [edge(0, "min", -0.02), edge(0, "max", 0.02), edge(1, "min", -0.02), edge(1, "max", 0.02)];
    fig.setAttribute("viewBox", [x0, -y1, x1 - x0, y1 - y0].join(" "));
  }

  // Where a message about `path` (`links.0.mass`, `muscles.2`, `elbow`;
  // `json` for the JSON view) goes: the field it names, if one shows it,
  // and the error line of that field's row, else the one under the tables.
  function spot(path) {
    if (path === "json") return [$("arm-json"), $("arm-json-error")];
    const field = document.querySelector('#arm-editor [data-path="' + path + '"]');
    const line = $("arm-error-" + path.split(".").slice(0, 2).join("-"));
    return [field, line || $("arm-message")];
  }

  // The parser's messages, and the server's error object if any.
  function showErrors(server) {
    for (const c of document.querySelectorAll("#arm-editor .arm-error")) c.textContent = "";
    for (const el of document.querySelectorAll("#arm-editor [aria-invalid]")) el.removeAttribute("aria-invalid");
    const messages = [...broken.entries()];
    if (server) {
      // `arm.muscles[2].origin.at[0]` is about `muscles.2.origin.at.0`.
      const path = server.field && server.field.startsWith("arm.")
        ? server.field.slice(4).replace(/\[(\d+)\]/g, ".$1") : "";
      messages.push([path, (server.field ? server.field + ": " : "") + server.message]);
    }
    for (const [path, text] of messages) {
      const [field, target] = spot(path);
      if (field) field.setAttribute("aria-invalid", "true");
      target.textContent = (target.textContent ? target.textContent + " " : "") + text;
    }
    $("arm-json-error").hidden = !broken.has("json");
  }

  // Asks the server about the state: at most one check per pause in the
  // typing, and only the newest answer counts.
  function check() {
    clearTimeout(timer);
    const id = ++checks;
    showErrors(null);
    if (broken.size) {
      setStatus("invalid", "Not a number (or not JSON): fix the marked field.", "arm-status");
      return;
    }
    setStatus("checking", "Checking with the server…", "arm-status");
    timer = setTimeout(async () => {
      let body;
      try {
        body = hooks.request(copy(state));
      } catch (e) {
        if (id === checks) setStatus("idle", "Not checked: " + e.message, "arm-status");
        return;
      }
      try {
        const res = await fetch("/v1/plan", {
          method: "POST",
          headers: { "content-type": "application/json", accept: "application/json" },
          body: JSON.stringify(body),
        });
        const answer = await res.json();
        if (id !== checks) return;
        if (res.ok) {
          setStatus("valid", "The server plans the request with this arm.", "arm-status");
        } else if (res.status >= 500) {
          // Overloaded or too slow: no verdict on the arm.
          setStatus("error", "Could not check: " + res.status + " " + answer.error.message, "arm-status");
        } else {
          showErrors(answer.error);
          setStatus("invalid", "The server refuses this arm for the request: see the marked field.", "arm-status");
        }
      } catch (e) {
        if (id === checks) setStatus("error", "Could not check: " + e.message, "arm-status");
      }
    }, 250);
  }

  // The URL's `arm=`: absent for the defaults; the 34 numbers (links, then
  // each muscle's origin and insertion) and `p`/`n` for the elbow, joined
  // by `_`, when the state has the defaults' names and bodies; else JSON.
  function encode(arm) {
    if (same(arm, defaults)) return null;
    const rebuilt = decodeNumbers(numbers(arm));
    return rebuilt && same(rebuilt, arm) ? numbers(arm).join("_") : JSON.stringify(arm);
  }

  function numbers(arm) {
    const list = (v) => (Array.isArray(v) ? v : []);
    const links = list(valueAt(arm, ["links"])).flatMap((l) => LINK_KEYS.map(([k]) => valueAt(l, [k])));
    const ats = list(valueAt(arm, ["muscles"])).flatMap((m) => ENDS.flatMap((end) => list(valueAt(m, [end, "at"]))));
    return [...links, ...ats, valueAt(arm, ["elbow"]) === "negative" ? "n" : "p"];
  }

  function decodeNumbers(tokens) {
    const values = tokens.slice(0, -1).map(Number);
    if (tokens.length !== 35 || !values.every(Number.isFinite)) return null;
    const arm = copy(defaults);
    arm.links.forEach((l, i) => LINK_KEYS.forEach(([k], n) => { l[k] = values[5 * i + n]; }));
    arm.muscles.forEach((m, j) => ENDS.forEach((end, e) => { m[end].at = values.slice(10 + 4 * j + 2 * e, 12 + 4 * j + 2 * e); }));
    arm.elbow = tokens[34] === "n" ? "negative" : "positive";
    return arm;
  }

  function decode(text) {
    if (/^[-+.0-9e_]+_[pn]$/i.test(text)) {
      const arm = decodeNumbers(text.split("_"));
      if (!arm) throw new Error("arm= in the URL: expected 34 numbers and p or n, joined by _");
      return arm;
    }
    try {
      return JSON.parse(text);
    } catch (e) {
      throw new Error("arm= in the URL is not JSON: " + e.message);
    }
  }

  function saveUrl() {
    const params = new URLSearchParams(location.search);
    const code = encode(state);
    if (code === null) params.delete("arm");
    else params.set("arm", code);
    const q = params.toString();
    history.replaceState(null, "", location.pathname + (q ? "?" + q : "") + location.hash);
  }

  // After any change of the state, from `source` (a table input, the JSON
  // view, or neither): the other view, the figure, the URL, the check.
  function changed(source) {
    if (source !== $("arm-json")) showJson();
    if (source === $("arm-json") || !source) showTable(source);
    draw();
    saveUrl();
    check();
  }

  function edited(el) {
    const text = el.value.trim();
    const v = text === "" ? NaN : Number(text);
    if (!Number.isFinite(v)) {
      broken.set(el.dataset.path, el.getAttribute("aria-label") + " must be a number");
      check();
      return;
    }
    broken.delete(el.dataset.path);
    put(pathOf(el), v);
    changed(el);
  }

  function typedJson() {
    try {
      state = JSON.parse($("arm-json").value);
      broken.delete("json");
    } catch (e) {
      broken.set("json", "JSON: " + e.message);
      check();
      return;
    }
    changed($("arm-json"));
  }

  // A file holds an arm, or something that carries one (a plan request, a
  // calibration's answer): its `arm` is taken then.
  async function loaded(file) {
    try {
      const v = JSON.parse(await file.text());
      const carried = v && typeof v === "object" && !("links" in v || "muscles" in v || "elbow" in v) && v.arm;
      set(carried || v);
    } catch (e) {
      broken.set("json", file.name + ": " + e.message);
      check();
    }
  }

  function set(arm) {
    state = copy(arm);
    broken.clear();
    changed(null);
  }

  function init(defaultArm, h) {
    defaults = defaultArm;
    hooks = h;
    buildTables();
    $("arm-json").addEventListener("input", typedJson);
    $("arm-elbow").addEventListener("change", () => {
      put(["elbow"], $("arm-elbow").value);
      changed($("arm-elbow"));
    });
    $("arm-reset").addEventListener("click", () => set(defaults));
    $("arm-download").addEventListener("click", () => saveJson(state, "musculoplan-arm.json"));
    $("arm-file").addEventListener("change", () => {
      const file = $("arm-file").files[0];
      if (file) loaded(file);
      $("arm-file").value = "";
    });
    const wanted = new URLSearchParams(location.search).get("arm");
    try {
      set(wanted === null ? defaults : decode(wanted));
    } catch (e) {
      set(defaults);
      throw e;
    }
  }

  // The state for a request; refused while a field does not parse.
  function get() {
    const [first] = broken.values();
    if (first) throw new Error("arm: " + first);
    return copy(state);
  }

  // The form changed: the poses drawn and the request checked with it.
  function refresh() {
    draw();
    check();
  }

  return { init, get, set, refresh };
})();

// The calibration panel (calibration.js) reads the edited arm as its prior
// and hands a fitted arm back through these.
window.musculoplanArm = () => Arm.get();
window.musculoplanSetArm = (arm) => Arm.set(arm);
