/* The viewer's namespace and its page model: the inlined data, the URL's settings, the fitted
 * parameter sets (time-lapse) and the mutable state with its dirty flags. Every viewer module
 * adds to SW_VIEWER (no ES modules: build.py inlines the files, in order, into the one page);
 * main.js wires them. Conventions: docs/RENDERER.md; this page: docs/VIEWER.md. */
"use strict";
var SW_VIEWER = {};
// the most balls on the water: the size of the shader's ball arrays, named once in
// glsl/balls.glsl.js (the pipeline checks it against the compiled program)
SW_VIEWER.MAX_BALLS = SW_GLSL.MAX_BALLS;
// the water rule, stillwave.masks.is_water: a mask value (0..255) at or above
// stillwave.masks.WATER_THRESHOLD is water; build.py writes the threshold (SW_PY) from Python.
// Every mask test of the page goes through isWater (the GLSL's MASK_WATER is the same rule).
SW_VIEWER.MASK_THRESHOLD = SW_PY.WATER_THRESHOLD;
SW_VIEWER.isWater = function (v) { return v >= SW_VIEWER.MASK_THRESHOLD; };

SW_VIEWER.fail = function (msg) {
  const box = document.getElementById("error");
  box.textContent = msg;
  box.hidden = false;
};
SW_VIEWER.median = function (a) {
  const s = [...a].sort((x, y) => x - y);
  const m = s.length >> 1;
  return s.length % 2 ? s[m] : 0.5 * (s[m - 1] + s[m]);
};
SW_VIEWER.hexColor = function (h) {
  const v = parseInt(h.slice(1), 16);
  return [(v >> 16 & 255) / 255, (v >> 8 & 255) / 255, (v & 255) / 255];
};
SW_VIEWER.b64 = function (bytes) {
  let s = "";
  for (let i = 0; i < bytes.length; i += 8192) s += String.fromCharCode.apply(null, bytes.subarray(i, i + 8192));
  return btoa(s);
};

// the page's model: what every module shares (main.js adds the canvas, GL context and modules)
SW_VIEWER.model = function (data, qs) {
  const specs = data.specs;
  const settings = { ...data.settings };
  if (qs.get("steps")) settings.march_steps = Math.max(1, Math.min(512, Number(qs.get("steps"))));
  const sets = data.sets;
  // time-lapse (paper §6): median wave and camera parameters, interpolated colours and light
  const medianGeometry = {};
  for (const s of specs) if (s.geometry) medianGeometry[s.name] = SW_VIEWER.median(sets.map((p) => p[s.name]));
  function fittedAt(tl) {
    const i0 = Math.min(Math.floor(tl), sets.length - 1), i1 = Math.min(i0 + 1, sets.length - 1), f = tl - i0;
    const out = {};
    for (const s of specs) {
      if (sets.length > 1 && s.geometry) out[s.name] = medianGeometry[s.name];
      else out[s.name] = sets[i0][s.name] * (1 - f) + sets[i1][s.name] * f;
    }
    return out;
  }
  const state = {
    params: fittedAt(0),
    time: Number(qs.get("t") || 0),
    playing: qs.get("paused") !== "1",
    speed: 1.0,
    mode: qs.get("mode") || settings.mode,
    geometry: qs.get("geometry") || "pixel",   // "pixel": per-pixel intersection; "grid": projected grid
    window: [0, 0, 1, 1],
    balls: [],
    // the ball controls' initial values live once, in the page's markup
    ball: { radius: Number(document.getElementById("ball-radius").value), color: document.getElementById("ball-color").value },
    placing: false,
    ballRefraction: true,
    ballReflection: true,
    tl: 0,
    frames: 0,
    maskEdge: false,   // the mask-edge overlay (js/maskedge.js)
  };
  return {
    data, qs, specs, settings, sets, fittedAt, state,
    dirty: { spectrum: true, precompute: true, frame: true },
    aspect: data.width / data.height,
    W: data.width, H: data.height,
  };
};
