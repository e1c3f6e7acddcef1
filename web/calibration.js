// The calibration panel of the planner page: fits the page's arm to measured
// rest poses (pasted, or measured on a connected rig through the bridge),
// designs the tensions to measure them with, draws nominal against fitted
// attachment points with their posterior σ, and hands the fitted arm back to
// the page. Same-origin requests only; the bridge token lives in its input
// and in the requests' Authorization header, nowhere else (not in the URL,
// not in storage). A failed request shows the server's error object
// (code, field, message) in #cal-error.
"use strict";

(() => {
  // Fitted offsets from nominal and the 1σ ellipses are drawn this many
  // times larger: a 0.5 mm σ is 10 mm on a drawing of a 0.5 m arm.
  const EXAGGERATION = 20;
  // How often a rig run's progress is read [ms].
  const POLL_MS = 500;
  const TERMINAL = ["completed", "stopped", "aborted", "failed"];

  const $ = (id) => document.getElementById(id);
  // The SVG namespace, from the drawing's element (HTML parsing puts it there).
  const SVG = $("cal-drawing").namespaceURI;
  let defaults = null;
  // The arm the last result was fitted from (nominal) and the result.
  let fitted = null;
  // The rig run being polled: {id, token}; the token only for its requests.
  let run = null;

  // The page's arm: the arm editor's (`window.musculoplanArm()`, which may
  // return a promise) when the page has one, else the server's default arm.
  async function currentArm() {
    if (typeof window.musculoplanArm === "function") return await window.musculoplanArm();
    return await defaultArm();
  }

  async function defaultArm() {
    if (!defaults) defaults = await request("GET", "/v1/defaults");
    return defaults;
  }

  // An arm with every part the drawing needs: omitted links or muscles are
  // the defaults, as the server reads them.
  async function complete(arm) {
    const d = await defaultArm();
    return {
      links: (arm && arm.links) || d.links,
      muscles: (arm && arm.muscles) || d.muscles,
      elbow: (arm && arm.elbow) || d.elbow || "positive",
    };
  }

  // A failed request as an Error carrying the server's error object.
  async function failure(path, res) {
    const err = new Error(path + ": " + res.status + " " + res.statusText);
    err.api = { code: "http_" + res.status, field: null, message: res.statusText };
    try {
      const body = await res.json();
      if (body && body.error) {
        err.api = body.error;
        err.message = path + ": " + res.status + " " + body.error.code + ": " + body.error.message;
      }
    } catch (_) {
      // Not JSON: keep the status line.
    }
    return err;
  }

  // `method path` with a JSON `body` (an object, or text already JSON);
  // `token` adds the bridge's bearer authorisation.
  async function request(method, path, body, token) {
    const headers = { accept: "application/json" };
    if (body !== undefined) headers["content-type"] = "application/json";
    if (token) headers.authorization = "Bearer " + token;
    const res = await fetch(path, {
      method,
      headers,
      body: body === undefined ? undefined : typeof body === "string" ? body : JSON.stringify(body),
      cache: "no-store",
      credentials: "omit",
    });
    if (!res.ok) throw await failure(path, res);
    return res.json();
  }

  function setStatus(state, text) {
    const s = $("cal-status");
    s.dataset.state = state;
    s.textContent = text;
  }

  function clearError() {
    $("cal-error").hidden = true;
    for (const k of ["code", "field", "message"]) $("cal-error-" + k).textContent = "";
  }

  function showError(e) {
    const api = e.api || { code: "client", field: null, message: e.message };
    $("cal-error-code").textContent = api.code;
    $("cal-error-field").textContent = api.field || "—";
    $("cal-error-message").textContent = api.message;
    $("cal-error").hidden = false;
    setStatus("error", "Failed: " + e.message);
  }

  function number(id) {
    const v = $(id).valueAsNumber;
    if (!Number.isFinite(v)) {
      throw new Error($(id).closest("label").textContent.trim() + " must be a number");
    }
    return v;
  }

  // The noise of each kind of pose the pasted text uses (the API wants
  // exactly those); found in the text, so that text the server will refuse
  // still reaches it and gets its answer.
  function noiseFor(text) {
    const kinds = ["joints", "point"].filter((k) => text.includes('"' + k + '"'));
    const noise = {};
    for (const k of kinds.length ? kinds : ["joints"]) noise[k] = number("cal-noise-" + k);
    return noise;
  }

  // A position the server gives as "line L column C" of the body it read
  // (C counted in UTF-8 bytes from 1), told instead as the line and column
  // (in characters) of the pasted `text`, which the body holds after
  // `prefix` (one line); null for a position outside the text.
  function pastedPosition(prefix, text, line, column) {
    const bytes = (s) => new TextEncoder().encode(s);
    const lines = text.split("\n");
    const at = line === 1 ? column - bytes(prefix).length : column;
    const own = lines[line - 1];
    if (own === undefined || at < 1 || at > bytes(own).length + 1) return null;
    const before = new TextDecoder().decode(bytes(own).slice(0, at - 1));
    return { line, column: [...before].length + 1 };
  }

  // `e` with a syntax error's position moved from the body the page built
  // to the pasted text.
  function inPasted(e, prefix, text) {
    const api = e.api;
    const m = api && /at line (\d+) column (\d+)/.exec(api.message || "");
    const p = m && pastedPosition(prefix, text, Number(m[1]), Number(m[2]));
    if (p) {
      const where = "at line " + p.line + " column " + p.column + " of the pasted measurements";
      api.message = api.message.replace(m[0], where);
      e.message = e.message.replace(m[0], where);
    }
    return e;
  }

  // (a) Fit pasted measurements. The pasted text goes into the body as it
  // is: the server is the one judge of it (NaN, too few poses, a pose out
  // of reach), and its error names the field, and for a syntax error the
  // line and column of the pasted text.
  async function fitPasted() {
    clearError();
    setStatus("running", "Fitting…");
    const text = $("cal-measurements").value;
    let prefix = "";
    try {
      const arm = await currentArm();
      const head = JSON.stringify({ arm, prior_sigma: number("cal-prior-sigma"), noise: noiseFor(text) });
      prefix = head.slice(0, -1) + ',"measurements":';
      const body = prefix + text + "}";
      await showResult(await request("POST", "/v1/calibrate", body), arm, "pasted rest poses");
    } catch (e) {
      showError(inPasted(e, prefix, text));
    }
  }

  function experiment() {
    return {
      count: Math.round(number("cal-count")),
      v_min: number("cal-v-min"),
      v_max: number("cal-v-max"),
      seed: Math.round(number("cal-seed")),
    };
  }

  // (c) Design the tensions on the page's arm and show them as JSON.
  async function design() {
    clearError();
    setStatus("running", "Designing tensions…");
    try {
      const body = Object.assign({ arm: await currentArm() }, experiment(), {
        noise: { joints: number("cal-noise-joints") },
        prior_sigma: number("cal-prior-sigma"),
      });
      const d = await request("POST", "/v1/calibrate/experiment", body);
      const out = $("cal-tensions");
      out.value = JSON.stringify(d.tensions);
      out.dataset.count = String(d.tensions.length);
      $("cal-design-out").hidden = false;
      setStatus("done", "Designed " + d.tensions.length + " tensions from " + d.candidates + " candidates.");
    } catch (e) {
      showError(e);
    }
  }

  // (b) Run the experiment on a rig through the bridge, then show its fit.
  async function runOnRig() {
    clearError();
    setStatus("running", "Starting the run…");
    const token = $("cal-token").value;
    try {
      const arm = await currentArm();
      const kind = $("cal-rig-noise").value;
      const body = {
        rig: $("cal-rig").value.trim(),
        arm,
        experiment: experiment(),
        noise: { [kind]: number("cal-noise-" + kind) },
        prior_sigma: number("cal-prior-sigma"),
      };
      const status = await request("POST", "/v1/calibrations", body, token);
      run = { id: status.id, token, arm };
      $("cal-run").disabled = true;
      $("cal-stop").disabled = false;
      showProgress(status);
      setTimeout(poll, POLL_MS);
    } catch (e) {
      showError(e);
    }
  }

  async function poll() {
    if (!run) return;
    const current = run;
    try {
      const status = await request("GET", "/v1/calibrations/" + current.id, undefined, current.token);
      showProgress(status);
      if (!TERMINAL.includes(status.state)) {
        setTimeout(poll, POLL_MS);
        return;
      }
      endRun();
      if (status.state === "completed") {
        await showResult(status.result, current.arm, "calibration " + status.id + " on " + status.rig);
      } else {
        // Stopped on request is no failure; aborted and failed are.
        setStatus(status.state === "stopped" ? "stopped" : "error",
          "Calibration " + status.id + " " + status.state + (status.reason ? ": " + status.reason : "."));
      }
    } catch (e) {
      endRun();
      showError(e);
    }
  }

  function endRun() {
    run = null;
    $("cal-run").disabled = false;
    $("cal-stop").disabled = true;
  }

  // The poll reports the run's end; a stop that fails is shown.
  async function stopRun() {
    if (!run) return;
    const current = run;
    setStatus("running", "Stopping calibration " + current.id + "…");
    try {
      await request("POST", "/v1/calibrations/" + current.id + "/stop", undefined, current.token);
    } catch (e) {
      showError(e);
    }
  }

  function showProgress(status) {
    const done = status.poses.length;
    const total = status.tensions.length;
    const bar = $("cal-progress");
    bar.max = total;
    bar.value = done;
    $("cal-run-state").textContent = status.state;
    $("cal-run-done").textContent = String(done);
    $("cal-run-total").textContent = String(total);
    $("cal-run-id").textContent = String(status.id);
    $("cal-run-box").hidden = false;
    if (!TERMINAL.includes(status.state)) {
      setStatus("running", "Calibration " + status.id + ": " + status.state + ", " + done + " / " + total + " poses.");
    }
  }

  function text(id, value, data) {
    const el = $(id);
    el.textContent = value;
    el.dataset.value = String(data === undefined ? value : data);
  }

  async function showResult(result, nominal, source) {
    fitted = { result, nominal };
    text("cal-fit-status", result.status);
    text("cal-iterations", String(result.iterations), result.iterations);
    const rejected = $("cal-rejected");
    rejected.replaceChildren(...result.rejected.map((r) => item("pose " + r.index + ": " + r.reason)));
    rejected.dataset.count = String(result.rejected.length);
    const unobserved = $("cal-unobserved");
    unobserved.replaceChildren(...result.observability.unobserved.map(item));
    unobserved.dataset.count = String(result.observability.unobserved.length);
    showStd(result.std);
    $("cal-result").hidden = false;
    $("cal-use").disabled = typeof window.musculoplanSetArm !== "function";
    $("cal-download").disabled = false;
    await draw(nominal, result);
    const outliers = result.outliers.map((o) => "pose " + o.index + " (" + o.residual.toFixed(0) + " σ)");
    setStatus("done", "Fitted " + source + ": " + result.status +
      (result.reason ? " (" + result.reason + ")" : "") + " after " + result.iterations +
      " iterations, " + result.rejected.length + " poses rejected, " + outliers.length +
      " outliers left out" + (outliers.length ? ": " + outliers.join(", ") : "") + ".");
  }

  function item(s) {
    const li = document.createElement("li");
    li.textContent = s;
    return li;
  }

  // σ per coordinate in millimetres; data-value keeps the metres exactly.
  function showStd(std) {
    const body = $("cal-std").tBodies[0];
    body.replaceChildren();
    for (const m of std) {
      const tr = document.createElement("tr");
      const th = document.createElement("th");
      th.textContent = m.name;
      tr.appendChild(th);
      for (const end of ["origin", "insertion"]) {
        m[end].forEach((v, i) => {
          const td = document.createElement("td");
          td.id = "cal-std-" + m.name + "-" + end + "-" + i;
          td.textContent = (v * 1e3).toFixed(3);
          td.dataset.value = String(v);
          tr.appendChild(td);
        });
      }
      body.appendChild(tr);
    }
  }

  // The pose the arm is drawn at: the goal of the page's request on the
  // arm's elbow branch, or θ = (π/2, π/2) when there is none it reaches.
  function pose(links, elbow) {
    const l1 = links[0].length;
    const l2 = links[1].length;
    const gx = $("goal-x") ? $("goal-x").valueAsNumber : NaN;
    const gy = $("goal-y") ? $("goal-y").valueAsNumber : NaN;
    const c2 = (gx * gx + gy * gy - l1 * l1 - l2 * l2) / (2 * l1 * l2);
    if (Number.isFinite(c2) && Math.abs(c2) < 1) {
      const t2 = (elbow === "negative" ? -1 : 1) * Math.acos(c2);
      const t1 = Math.atan2(gy, gx) - Math.atan2(l2 * Math.sin(t2), l1 + l2 * Math.cos(t2));
      return { theta: [t1, t2], label: "at the goal (" + gx + ", " + gy + ") m" };
    }
    return { theta: [Math.PI / 2, Math.PI / 2], label: "at θ = (π/2, π/2)" };
  }

  // Each body's rotation and the position of its joint, at `theta`.
  function frames(links, theta) {
    const a1 = theta[0];
    const a2 = theta[0] + theta[1];
    const elbow = [links[0].length * Math.cos(a1), links[0].length * Math.sin(a1)];
    const hand = [elbow[0] + links[1].length * Math.cos(a2), elbow[1] + links[1].length * Math.sin(a2)];
    return { angle: [0, a1, a2], joint: [[0, 0], [0, 0], elbow], elbow, hand };
  }

  function place(f, body, at) {
    const a = f.angle[body];
    const [c, s] = [Math.cos(a), Math.sin(a)];
    const j = f.joint[body];
    return [j[0] + c * at[0] - s * at[1], j[1] + s * at[0] + c * at[1]];
  }

  function el(name, attrs, textContent) {
    const e = document.createElementNS(SVG, name);
    for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, String(v));
    if (textContent !== undefined) e.textContent = textContent;
    return e;
  }

  // The arm at a representative pose with every attachment point: nominal
  // (open circles) and fitted (filled squares, offset from nominal drawn
  // EXAGGERATION times), the fitted point's posterior 1σ ellipse (also
  // EXAGGERATION times, axes along its body's frame). Units: millimetres,
  // y up.
  async function draw(nominalArm, result) {
    const nominal = await complete(nominalArm);
    const fit = await complete(result.arm);
    const p = pose(nominal.links, nominal.elbow);
    const f = frames(nominal.links, p.theta);
    const mm = (q) => [q[0] * 1e3, -q[1] * 1e3];
    const points = [];
    nominal.muscles.forEach((m, j) => {
      for (const end of ["origin", "insertion"]) {
        const a = m[end];
        const b = fit.muscles[j][end];
        const at = a.at.map((v, i) => v + EXAGGERATION * (b.at[i] - v));
        const std = result.std[j] ? result.std[j][end] : [0, 0];
        points.push({
          name: m.name,
          end,
          body: a.body,
          nominal: mm(place(f, a.body, a.at)),
          fitted: mm(place(f, b.body, at)),
          std,
        });
      }
    });
    const all = points.flatMap((q) => [q.nominal, q.fitted]).concat([[0, 0], mm(f.elbow), mm(f.hand)]);
    const pad = 40;
    const xs = all.map((q) => q[0]);
    const ys = all.map((q) => q[1]);
    const x0 = Math.min(...xs) - pad;
    const y0 = Math.min(...ys) - pad;
    const w = Math.max(...xs) + pad - x0;
    // Marker size, and the legend's room below the arm (7 lines of text).
    const size = w / 60;
    const top = Math.max(...ys) + pad;
    const h = top - y0 + 12 * size;
    const svg = $("cal-drawing");
    svg.replaceChildren();
    svg.setAttribute("viewBox", [x0, y0, w, h].map((v) => v.toFixed(3)).join(" "));
    svg.dataset.exaggeration = String(EXAGGERATION);
    points.forEach((q) => {
      const other = points.find((r) => r.name === q.name && r.end !== q.end);
      if (q.end === "origin") {
        svg.appendChild(el("line", {
          x1: q.nominal[0], y1: q.nominal[1], x2: other.nominal[0], y2: other.nominal[1],
          stroke: "#b0b0b8", "stroke-width": size / 5, "stroke-dasharray": size / 2, class: "muscle",
        }));
      }
    });
    const limb = [[0, 0], mm(f.elbow), mm(f.hand)];
    svg.appendChild(el("polyline", {
      points: limb.map((q) => q.join(",")).join(" "),
      fill: "none", stroke: "#1d1d1f", "stroke-width": size / 1.5, "stroke-linecap": "round", class: "links",
    }));
    for (const q of limb) svg.appendChild(el("circle", { cx: q[0], cy: q[1], r: size / 1.2, fill: "#1d1d1f", class: "joint" }));
    for (const q of points) {
      const deg = (-f.angle[q.body] * 180) / Math.PI;
      const common = { "data-muscle": q.name, "data-end": q.end };
      svg.appendChild(el("ellipse", Object.assign({
        cx: q.fitted[0], cy: q.fitted[1],
        rx: q.std[0] * 1e3 * EXAGGERATION, ry: q.std[1] * 1e3 * EXAGGERATION,
        transform: "rotate(" + deg + " " + q.fitted[0] + " " + q.fitted[1] + ")",
        fill: "#d62728", "fill-opacity": 0.15, stroke: "#d62728", "stroke-width": size / 8,
        class: "std-ellipse", "data-std": q.std.join(","),
      }, common)));
      svg.appendChild(el("circle", Object.assign({
        cx: q.nominal[0], cy: q.nominal[1], r: size / 2,
        fill: "white", stroke: "#1f77b4", "stroke-width": size / 5, class: "nominal-point",
      }, common)));
      svg.appendChild(el("rect", Object.assign({
        x: q.fitted[0] - size / 3, y: q.fitted[1] - size / 3, width: (2 * size) / 3, height: (2 * size) / 3,
        fill: "#d62728", class: "fitted-point",
      }, common)));
    }
    const marks = points.flatMap((q) => [q.nominal, q.fitted]).map((c) => box(c, [0.6 * size, 0.6 * size]));
    const labelled = points.filter((q) => q.end === "origin" || q.body === 2);
    for (const { at, text } of placeLabels(labelled, marks, size)) {
      svg.appendChild(el("text", { x: at[0], y: at[1], "font-size": size * 1.6, fill: "#5a5a60", class: "point-label" }, text));
    }
    legend(svg, x0 + size, top + size, size, p.label);
  }

  // The box of half-extents `half` around `centre` (SVG units).
  function box(centre, half) {
    return { x0: centre[0] - half[0], x1: centre[0] + half[0], y0: centre[1] - half[1], y1: centre[1] + half[1] };
  }

  function overlap(a, b) {
    const w = Math.min(a.x1, b.x1) - Math.max(a.x0, b.x0);
    const h = Math.min(a.y1, b.y1) - Math.max(a.y0, b.y0);
    return w > 0 && h > 0 ? w * h : 0;
  }

  // A label (m3i: muscle m3's insertion) beside each point's nominal
  // marker, each at the first of eight places around it whose text box
  // (a generous 0.62 em per character) meets no marker and no label placed
  // before it; where every place meets one, the place of least overlap.
  function placeLabels(points, marks, size) {
    const font = size * 1.6;
    const placed = [];
    return points.map((q) => {
      const text = q.name + (q.end === "origin" ? "o" : "i");
      const half = [(0.62 * font * text.length) / 2, font / 2];
      const gap = 0.7 * size;
      const [x, y] = q.nominal;
      const around = [[1, -1], [1, 1], [-1, -1], [-1, 1], [0, -1], [0, 1], [1, 0], [-1, 0]];
      let best = null;
      for (const [dx, dy] of around) {
        const centre = [x + dx * (gap + half[0]), y + dy * (gap + half[1])];
        const b = box(centre, half);
        const cost = marks.concat(placed).reduce((sum, o) => sum + overlap(b, o), 0);
        if (!best || cost < best.cost) best = { b, centre, cost };
        if (cost === 0) break;
      }
      placed.push(best.b);
      // The text's start and baseline for its box.
      return { text, at: [best.b.x0, best.centre[1] + 0.35 * font] };
    });
  }

  function legend(svg, x, y, size, label) {
    const font = size * 1.6;
    const rows = [
      [el("circle", { cx: x + size, cy: y, r: size / 2, fill: "white", stroke: "#1f77b4", "stroke-width": size / 5 }), "nominal attachment point"],
      [el("rect", { x: x + size - size / 3, y: y + 2.2 * font - size / 3, width: (2 * size) / 3, height: (2 * size) / 3, fill: "#d62728" }), "fitted, offset from nominal ×" + EXAGGERATION],
      [el("ellipse", { cx: x + size, cy: y + 4.4 * font, rx: size, ry: size / 2, fill: "#d62728", "fill-opacity": 0.15, stroke: "#d62728", "stroke-width": size / 8 }), "posterior 1σ per coordinate ×" + EXAGGERATION + " (axes along its body)"],
    ];
    const g = el("g", { class: "legend" });
    rows.forEach(([mark, caption], i) => {
      g.appendChild(mark);
      g.appendChild(el("text", { x: x + 3 * size, y: y + i * 2.2 * font + font / 3, "font-size": font, fill: "#1d1d1f" }, caption));
    });
    g.appendChild(el("text", { x: x, y: y + 6.6 * font, "font-size": font, fill: "#5a5a60", class: "pose" },
      "drawn " + label + "; units mm"));
    svg.appendChild(g);
  }

  function useFitted() {
    if (fitted && typeof window.musculoplanSetArm === "function") {
      window.musculoplanSetArm(fitted.result.arm);
      setStatus("done", "The fitted arm is the page's arm now.");
    }
  }

  function download() {
    if (!fitted) return;
    const blob = new Blob([JSON.stringify(fitted.result.arm, null, 2)], { type: "application/json" });
    const a = document.createElement("a");
    a.href = URL.createObjectURL(blob);
    a.download = "musculoplan-fitted-arm.json";
    document.body.appendChild(a);
    a.click();
    a.remove();
    URL.revokeObjectURL(a.href);
  }

  function init() {
    $("cal-fit-form").addEventListener("submit", (ev) => {
      ev.preventDefault();
      fitPasted();
    });
    $("cal-rig-form").addEventListener("submit", (ev) => {
      ev.preventDefault();
      runOnRig();
    });
    $("cal-design").addEventListener("click", design);
    $("cal-stop").addEventListener("click", stopRun);
    $("cal-use").addEventListener("click", useFitted);
    $("cal-download").addEventListener("click", download);
    $("cal-tensions").addEventListener("focus", (ev) => ev.target.select());
  }

  init();
})();
