// The helpers the page's scripts share (app.js, arm.js): element lookup,
// status lines, and saving a JSON file.
"use strict";

const $ = (id) => document.getElementById(id);

// A status line's state (its `data-state`, which the styles and the
// browser test read) and text.
function setStatus(state, text, id = "status") {
  const s = $(id);
  s.dataset.state = state;
  s.textContent = text;
}

// Saves `value` as the JSON file `name` (a download of a blob: no server
// round trip).
function saveJson(value, name) {
  const blob = new Blob([JSON.stringify(value, null, 2) + "\n"], { type: "application/json" });
  const a = document.createElement("a");
  a.href = URL.createObjectURL(blob);
  a.download = name;
  document.body.appendChild(a);
  a.click();
  a.remove();
  URL.revokeObjectURL(a.href);
}
