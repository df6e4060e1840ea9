/* The panel: one slider per parameter, generated from the Python parameter definition
 * (stillwave.params.PARAM_SPECS, inlined by build.py: names, ranges, defaults, units, groups),
 * play / pause / speed, reset, JSON export, screenshot, the reflection / surface menus, the
 * beach-ball controls and the time-lapse slider. */
"use strict";
// parameters whose change needs a new initial spectrum / a new collision precompute
SW_VIEWER.WAVE_NAMES = ["windspeed", "winddir", "patch_size"];
SW_VIEWER.CAMERA_NAMES = ["height", "angle", "fov"];

SW_VIEWER.controls = function (app) {
  const { specs, sets, state, dirty } = app;
  const $ = (id) => document.getElementById(id);
  const sliders = {};
  function fmt(v) { return Math.abs(v) >= 100 ? v.toFixed(1) : v.toFixed(3); }
  function buildSliders() {
    const box = $("params");
    const groups = {};
    for (const s of specs) {
      if (!groups[s.group]) {
        const fs = document.createElement("fieldset");
        const lg = document.createElement("legend");
        lg.textContent = s.group;
        fs.appendChild(lg);
        box.appendChild(fs);
        groups[s.group] = fs;
      }
      const row = document.createElement("label");
      row.className = "param";
      row.title = s.doc + (s.unit ? ` (${s.unit})` : "");
      const name = document.createElement("span");
      name.textContent = s.name + (s.unit ? ` [${s.unit}]` : "");
      const input = document.createElement("input");
      input.type = "range";
      input.name = s.name;
      input.id = "p-" + s.name;
      input.min = String(s.lo);
      input.max = String(s.hi);
      input.step = "any";
      input.dataset.default = String(s.default);
      input.value = String(state.params[s.name]);
      const out = document.createElement("output");
      out.textContent = fmt(state.params[s.name]);
      input.addEventListener("input", () => {
        setParam(s.name, Number(input.value));
        out.textContent = fmt(state.params[s.name]);
      });
      row.append(name, input, out);
      groups[s.group].appendChild(row);
      sliders[s.name] = { input, out };
    }
  }
  function syncSliders() {
    for (const s of specs) {
      sliders[s.name].input.value = String(state.params[s.name]);
      sliders[s.name].out.textContent = fmt(state.params[s.name]);
    }
  }
  function setParam(name, v) {
    const s = specs.find((x) => x.name === name);
    if (!s) throw new Error(`unknown parameter ${name}`);
    v = Math.min(s.hi, Math.max(s.lo, Number(v)));
    if (state.params[name] === v) return;
    state.params[name] = v;
    if (SW_VIEWER.WAVE_NAMES.includes(name)) dirty.spectrum = true;
    if (SW_VIEWER.CAMERA_NAMES.includes(name)) dirty.precompute = true;
    dirty.frame = true;
  }
  function setParams(obj) {
    for (const [k, v] of Object.entries(obj)) setParam(k, v);
    syncSliders();
  }
  // back to the fitted values at the current time-lapse position
  function resetParams() {
    state.params = app.fittedAt(state.tl);
    dirty.spectrum = dirty.precompute = dirty.frame = true;
    syncSliders();
  }
  // the time-lapse position s in [0, sets - 1]: colours and light follow, geometry stays
  function setTimelapse(s) {
    state.tl = Math.min(sets.length - 1, Math.max(0, s));
    const f = app.fittedAt(state.tl);
    for (const sp of specs) if (!sp.geometry) state.params[sp.name] = f[sp.name];
    syncSliders();
    dirty.frame = true;
  }
  function exportJSON() {
    const set = {};
    for (const s of specs) set[s.name] = state.params[s.name];
    // the balls as `stillwave render --ball U,V,RADIUS,COLOUR` and scene.json hold them
    const balls = state.balls.map((b) => ({ u: b.u, v: b.v, radius: b.radius, color: b.color }));
    return JSON.stringify({ format: app.data.export_format, version: 1, sets: [set], ...(balls.length ? { balls } : {}) }, null, 2);
  }
  function download(name, href) {
    const a = document.createElement("a");
    a.href = href;
    a.download = name;
    document.body.appendChild(a);
    a.click();
    a.remove();
  }
  function screenshotDataURL() {
    app.pipeline.renderFrame();
    return app.canvas.toDataURL("image/png");
  }
  function setPlaying(on) { state.playing = on; updatePlay(); }
  function updatePlay() { $("play").textContent = state.playing ? "pause" : "play"; }
  function setMode(m) { state.mode = m; dirty.precompute = dirty.frame = true; }
  function setGeometry(g) { state.geometry = g; dirty.frame = true; }
  function clearBalls() { state.balls = []; dirty.frame = true; }
  function status(msg) { $("status").textContent = msg; }
  function setClock() { $("clock").textContent = `t = ${state.time.toFixed(2)} s / ${app.settings.loop_seconds} s`; }

  // the sliders and the panel's listeners (after the scene has loaded)
  function build() {
    buildSliders();
    $("play").addEventListener("click", () => setPlaying(!state.playing));
    $("speed").addEventListener("input", (e) => { state.speed = Number(e.target.value); $("speed-out").textContent = state.speed.toFixed(2) + "x"; });
    $("reset").addEventListener("click", resetParams);
    $("export").addEventListener("click", () => {
      download("stillwave-params.json", URL.createObjectURL(new Blob([exportJSON() + "\n"], { type: "application/json" })));
    });
    $("screenshot").addEventListener("click", () => download("stillwave-frame.png", screenshotDataURL()));
    $("geometry").value = state.geometry;
    $("geometry").addEventListener("change", (e) => setGeometry(e.target.value));
    $("mode").value = state.mode;
    $("mode").addEventListener("change", (e) => setMode(e.target.value));
    $("view-reset").addEventListener("click", () => app.input.setWindow([0, 0, 1, 1]));
    $("mask-edge").addEventListener("change", (e) => app.edge.set(e.target.checked));
    $("place").addEventListener("change", (e) => { state.placing = e.target.checked; });
    // radius and colour apply to the next balls and to the last one placed
    const lastBall = () => state.balls[state.balls.length - 1];
    $("ball-radius").addEventListener("input", (e) => {
      state.ball.radius = Number(e.target.value);
      $("ball-radius-out").textContent = state.ball.radius.toFixed(2) + " m";
      if (lastBall()) { lastBall().radius = state.ball.radius; dirty.frame = true; }
    });
    $("ball-color").addEventListener("input", (e) => {
      state.ball.color = e.target.value;
      if (lastBall()) { lastBall().color = state.ball.color; dirty.frame = true; }
    });
    $("ball-refraction").addEventListener("change", (e) => { state.ballRefraction = e.target.checked; dirty.frame = true; });
    $("ball-reflection").addEventListener("change", (e) => { state.ballReflection = e.target.checked; dirty.frame = true; });
    $("clear-balls").addEventListener("click", clearBalls);
    if (sets.length > 1) {
      const tl = $("timelapse");
      $("timelapse-box").hidden = false;
      tl.max = String(sets.length - 1);
      tl.addEventListener("input", () => setTimelapse(Number(tl.value)));
    }
    updatePlay();
  }

  return { build, setParams, setTimelapse, setPlaying, setMode, setGeometry, clearBalls, exportJSON,
    screenshotDataURL, status, setClock };
};
