/* stillwave studio: the page. Plain JavaScript, no framework, no request beyond its own server.
 * Every request carries the launch's token (the X-Studio-Token header, or ?token= where the
 * browser makes the request: images, the event stream, the viewer frame, downloads).
 * One event stream per open scene (/api/scenes/NAME/events) brings its state: the stages, the
 * running job, the fit's energy curve, the files' times (a changed image is reloaded). */
"use strict";
(function () {
  const TOKEN = document.querySelector('meta[name="studio-token"]').content;
  const $ = (id) => document.getElementById(id);
  const qs = new URLSearchParams(location.search);
  const STAGE_WORDS = {
    scene: "Open the photo", segment: "Find the water", reflect: "Predict the reflections",
    fit: "Match the photo (fit)", render: "Render the loop video", view: "Write the viewer page", export: "Export",
  };
  const S = {
    info: null, name: null, es: null, snap: null, photoKey: null, maskKey: null, bestKey: null,
    viewerKey: null, viewerReady: false, undo: [], base: null, light: { k: 1, theta: 0 },
    marks: [], brushDirty: false, lastExportJob: null, shownError: null,
  };
  window.STUDIO = S; // for the tests

  function url(path, params) {
    const p = new URLSearchParams(params || {});
    p.set("token", TOKEN);
    return path + "?" + p.toString();
  }
  async function api(path, opts = {}) {
    const headers = Object.assign({ "X-Studio-Token": TOKEN }, opts.headers || {});
    let body = opts.body;
    if (opts.json !== undefined) { body = JSON.stringify(opts.json); headers["Content-Type"] = "application/json"; }
    let r;
    try {
      r = await fetch(path, { method: opts.method || (body !== undefined ? "POST" : "GET"), headers, body });
    } catch (e) {
      throw new Error("the studio does not answer (is `stillwave studio` still running?)");
    }
    const text = await r.text();
    let obj = null;
    try { obj = JSON.parse(text); } catch (e) { obj = null; }
    if (!r.ok) throw new Error((obj && obj.error) || text || `error ${r.status}`);
    return obj;
  }
  function say(msg) {
    const m = $("message");
    m.textContent = msg || "";
    m.hidden = !msg;
  }
  const fmtS = (s) => (s == null ? "" : s < 60 ? `${s.toFixed(1)} s` : `${Math.floor(s / 60)} min ${Math.round(s % 60)} s`);

  // --- opening a photo -------------------------------------------------------------------
  function uploadMsg(text, bad) {
    const m = $("upload-msg");
    m.textContent = text;
    m.className = bad ? "error" : "";
  }
  async function upload(file) {
    if (!file) return;
    const max = S.info ? S.info.max_upload : Infinity;
    if (file.size > max) {
      uploadMsg(`${file.name} is too large (${(file.size / 1e6).toFixed(1)} MB): the studio takes photos up to ${+(max / 1e6).toPrecision(3)} MB. Make it smaller first.`, true);
      return;
    }
    uploadMsg(`opening ${file.name}...`);
    try {
      const r = await api(url("/api/upload", { filename: file.name }), { method: "POST", body: file });
      uploadMsg(`opened ${file.name}`);
      await loadGallery();
      await openScene(r.name);
      runAnimate();
    } catch (e) {
      uploadMsg(String(e.message || e), true);
    }
  }
  function bindOpen() {
    const drop = $("drop");
    $("file").addEventListener("change", (e) => { upload(e.target.files[0]); e.target.value = ""; });
    ["dragenter", "dragover"].forEach((t) => drop.addEventListener(t, (e) => { e.preventDefault(); drop.classList.add("over"); }));
    ["dragleave", "drop"].forEach((t) => drop.addEventListener(t, (e) => { e.preventDefault(); drop.classList.remove("over"); }));
    drop.addEventListener("drop", (e) => upload(e.dataTransfer.files[0]));
    // a photo dropped anywhere else does not navigate away from the studio
    window.addEventListener("dragover", (e) => e.preventDefault());
    window.addEventListener("drop", (e) => { e.preventDefault(); if (e.target !== drop) upload(e.dataTransfer.files[0]); });
  }
  async function loadGallery() {
    const r = await api("/api/scenes");
    const g = $("gallery");
    g.textContent = "";
    if (!r.scenes.length) { g.innerHTML = '<p class="muted">none yet</p>'; return; }
    for (const s of r.scenes) {
      const c = document.createElement("div");
      c.className = "card" + (s.name === S.name ? " current" : "");
      c.dataset.name = s.name;
      c.title = s.name + (s.busy ? ` (${s.busy} running)` : "");
      const img = document.createElement("img");
      img.loading = "lazy";
      img.alt = s.name;
      img.src = url(`/api/scenes/${encodeURIComponent(s.name)}/thumb.jpg`, { v: s.updated });
      const cap = document.createElement("span");
      cap.textContent = s.name + (s.files.includes("loop.mp4") ? " \u2713" : "");
      c.append(img, cap);
      c.addEventListener("click", () => openScene(s.name));
      g.appendChild(c);
    }
  }

  // --- a scene ---------------------------------------------------------------------------
  async function openScene(name) {
    if (S.es) S.es.close();
    Object.assign(S, { name, snap: null, photoKey: undefined, maskKey: undefined, bestKey: undefined, viewerKey: null,
      viewerReady: false, followKey: null, seenJob: null, undo: [], marks: [], brushDirty: false, lastExportJob: null, shownError: null });
    $("overlay").hidden = true;
    $("viewer").removeAttribute("src");
    clearBrush();
    history.replaceState(null, "", location.pathname + location.search + "#scene=" + encodeURIComponent(name));
    $("work").hidden = false;
    $("welcome").hidden = true;
    $("scene-name").textContent = name;
    $("marks").textContent = "";
    $("edit").hidden = true;
    $("viewer-none").hidden = false;
    $("best").hidden = true;
    $("best-none").hidden = false;
    $("x-result").textContent = "";
    say("");
    for (const c of document.querySelectorAll(".card")) c.classList.toggle("current", c.dataset.name === name);
    const snap = await api(`/api/scenes/${encodeURIComponent(name)}`);
    render(snap);
    S.es = new EventSource(url(`/api/scenes/${encodeURIComponent(name)}/events`));
    S.es.onmessage = (e) => { if (S.name === name) render(JSON.parse(e.data)); };
  }
  const sceneApi = (what) => `/api/scenes/${encodeURIComponent(S.name)}/${what}`;
  const running = () => S.snap && S.snap.job && ["starting", "running"].includes(S.snap.job.state);

  function render(snap) {
    const prev = S.snap;
    S.snap = snap;
    const sc = snap.scene, job = snap.job;
    if (sc.error) { say(sc.error); return; }
    const p = sc.params;
    $("scene-info").textContent = `${sc.width}\u00d7${sc.height}` +
      (sc.water_fraction != null ? `, water ${(sc.water_fraction * 100).toFixed(1)} %` : "") +
      (p ? `, wind ${p.windspeed.toFixed(1)} m/s, camera ${p.height.toFixed(1)} m, lens ${p.fov.toFixed(0)}\u00b0` : "");
    renderStages(sc, job);
    renderImages(sc);
    drawCurve(snap.curve, sc.fit);
    // the job's state, its errors, its buttons
    const busy = running();
    $("run").disabled = busy;
    $("rerun").disabled = busy || !sc.done.segment;
    $("cancel").disabled = !busy;
    for (const id of ["x-video", "x-still", "x-viewer"]) $(id).disabled = busy || !sc.done.segment;
    $("x-params").disabled = busy || !S.viewerReady;
    $("brush-apply").disabled = busy || !S.brushDirty;
    $("run").textContent = sc.done.segment && !sc.done.view ? "Continue" : "Animate";
    if (job && job.id !== S.seenJob) { // a new job: the last one's error is no longer news
      S.seenJob = job.id;
      if (["starting", "running"].includes(job.state)) say("");
    }
    if (job) {
      const st = { running: "running", starting: "starting", done: "finished", failed: "failed", cancelled: "cancelled" }[job.state];
      $("job-state").textContent = `${job.kind}: ${st} (${fmtS(job.seconds)})${job.message && busy ? " \u2014 " + job.message : ""}`;
      $("log").textContent = job.log.join("\n");
      $("log").scrollTop = 1e9;
      const bar = job.kind.startsWith("export") ? $("x-bar") : $("job-bar");
      bar.style.width = `${Math.round((job.state === "done" ? 1 : job.progress || 0) * 100)}%`;
      if (job.state === "failed" && S.shownError !== job.id) {
        S.shownError = job.id;
        say(`${job.kind} failed: ${job.error}`);
        if (job.kind.startsWith("export")) $("x-result").textContent = "not written: see the message at the top";
      }
      if (job.kind === "segment" && job.state !== "running" && prev && prev.job && prev.job.state === "running") {
        $("mask-info").textContent = job.state === "done" ? (job.log.filter((l) => l.startsWith("hints:")).pop() || "mask updated") +
          " \u2014 press \u201cUpdate the animation\u201d to redo the later stages" : "";
        if (job.state === "done") { S.marks = []; $("marks").textContent = ""; clearBrush(); }
      }
      if (job.kind.startsWith("export") && job.state === "done" && S.lastExportJob === job.id) {
        S.lastExportJob = null;
        offerDownload(job.output);
      }
    }
    maybeLoadViewer(sc, busy);
  }

  function renderStages(sc, job) {
    const tbody = $("stages").tBodies[0];
    tbody.textContent = "";
    const animate = job && job.kind === "animate" ? job : null;
    for (const name of S.info.stages) {
      const tr = document.createElement("tr");
      const js = animate && animate.stages[name];
      let state = js ? js.state : sc.done[name] ? "done" : "todo";
      if (js && js.state === "waiting" && !["starting", "running"].includes(animate.state)) state = sc.done[name] ? "done" : "todo";
      const words = { done: "\u2713 done", kept: "\u2713 kept", running: "\u25b6 running", failed: "\u2717 failed",
        cancelled: "\u25a0 cancelled", waiting: "\u2026 waiting", todo: "not yet" }[state] || state;
      const secs = js && js.seconds != null && state !== "waiting" ? fmtS(js.seconds) : "";
      tr.innerHTML = "<td></td><td></td><td></td>";
      tr.dataset.stage = name;
      tr.dataset.state = state;
      tr.children[0].textContent = STAGE_WORDS[name];
      tr.children[1].textContent = words;
      tr.children[1].className = "st-" + state;
      tr.children[2].textContent = secs;
      tbody.appendChild(tr);
    }
  }

  function renderImages(sc) {
    const f = sc.files;
    const photo = sc.photo;
    if (photo && S.photoKey !== f[photo]) {
      S.photoKey = f[photo];
      $("photo").src = url(sceneApi(`file/${photo}`), { v: f[photo] });
      const cv = $("brush");
      cv.width = sc.width;
      cv.height = sc.height;
    }
    const mk = f["mask.png"] || null;
    if (mk !== S.maskKey) {
      S.maskKey = mk;
      const ov = $("overlay");
      if (mk) { ov.src = url(sceneApi("overlay.png"), { v: mk }); ov.hidden = !$("show-mask").checked; } else ov.hidden = true;
    }
    const bk = f["best.png"] || null;
    if (bk !== S.bestKey) {
      S.bestKey = bk;
      $("best").hidden = !bk;
      $("best-none").hidden = !!bk;
      if (bk) $("best").src = url(sceneApi("file/best.png"), { v: bk });
    }
  }

  function drawCurve(curve, fit) {
    const cv = $("curve"), g = cv.getContext("2d");
    const W = cv.width, H = cv.height, L = 46, R = 8, T = 8, B = 22;
    g.clearRect(0, 0, W, H);
    g.font = "11px system-ui, sans-serif";
    g.fillStyle = "#98a1ad";
    if (!curve || !curve.length) {
      g.fillText("no fit yet", L, H / 2);
      $("fit-info").textContent = "";
      return;
    }
    const xs = curve.map((c) => c[0]), ys = curve.map((c) => c[1]);
    const x0 = Math.min(...xs), x1 = Math.max(...xs, x0 + 1);
    let y0 = Math.min(...ys), y1 = Math.max(...ys);
    if (y1 - y0 < 1e-6) { y0 -= 0.01; y1 += 0.01; }
    const X = (x) => L + (x - x0) / (x1 - x0) * (W - L - R), Y = (y) => T + (y1 - y) / (y1 - y0) * (H - T - B);
    g.strokeStyle = "#313741";
    g.beginPath(); g.moveTo(L, T); g.lineTo(L, H - B); g.lineTo(W - R, H - B); g.stroke();
    g.fillText(y1.toFixed(3), 4, T + 8);
    g.fillText(y0.toFixed(3), 4, H - B);
    g.fillText(`${x0}`, L, H - 6);
    g.fillText(`${x1} evaluations`, W - R - 80, H - 6);
    g.strokeStyle = "#4aa3ff";
    g.lineWidth = 2;
    g.beginPath();
    curve.forEach((c, i) => (i ? g.lineTo(X(c[0]), Y(c[1])) : g.moveTo(X(c[0]), Y(c[1]))));
    g.stroke();
    g.fillStyle = "#4aa3ff";
    for (const c of curve.length <= 60 ? curve : [curve[curve.length - 1]]) {
      g.beginPath(); g.arc(X(c[0]), Y(c[1]), 3, 0, 2 * Math.PI); g.fill();
    }
    const last = curve[curve.length - 1];
    $("fit-info").textContent = `best energy ${last[1].toFixed(4)} after ${last[0]} evaluations, ${last[2].toFixed(1)} s` +
      (fit && fit.energy != null ? ` \u2014 final ${fit.energy.toFixed(4)}` : "");
  }

  // --- running ----------------------------------------------------------------------------
  async function runAnimate() {
    if (!S.name) return;
    say("");
    const budget = Number($("budget").value) || undefined;
    try {
      const r = await api(sceneApi("run"), { json: { budget_seconds: budget } });
      render({ ...S.snap, job: r.job });
    } catch (e) { say(String(e.message || e)); }
  }
  async function cancel() {
    try { await api(sceneApi("cancel"), { method: "POST" }); } catch (e) { say(String(e.message || e)); }
  }

  // --- the mask: clicks and the brush -----------------------------------------------------
  function tool() { return document.querySelector('input[name="tool"]:checked').value; }
  function photoXY(ev) {
    const cv = $("brush"), r = cv.getBoundingClientRect();
    const sc = S.snap.scene;
    const x = Math.min(sc.width - 1, Math.max(0, Math.floor((ev.clientX - r.left) / r.width * sc.width)));
    const y = Math.min(sc.height - 1, Math.max(0, Math.floor((ev.clientY - r.top) / r.height * sc.height)));
    return [x, y, (ev.clientX - r.left) / r.width, (ev.clientY - r.top) / r.height];
  }
  async function clickHint(ev) {
    const kind = tool();
    const [x, y, fx, fy] = photoXY(ev);
    const m = document.createElement("div");
    m.className = "mark " + kind;
    m.style.left = fx * 100 + "%";
    m.style.top = fy * 100 + "%";
    m.title = `${kind} at ${x},${y}`;
    $("marks").appendChild(m);
    $("mask-info").textContent = `${kind === "land" ? "not water" : "water"} at ${x},${y}: updating the mask...`;
    say("");
    try {
      const r = await api(sceneApi("hints"), { json: { [kind]: [[x, y]] } });
      render({ ...S.snap, job: r.job });
    } catch (e) { m.remove(); say(String(e.message || e)); $("mask-info").textContent = ""; }
  }
  function clearBrush() {
    const cv = $("brush");
    cv.getContext("2d").clearRect(0, 0, cv.width, cv.height);
    S.brushDirty = false;
    $("brush-apply").disabled = true;
    $("brush-clear").disabled = true;
  }
  function bindMask() {
    const cv = $("brush");
    let painting = false;
    const paint = (ev) => {
      const [x, y] = photoXY(ev);
      const g = cv.getContext("2d");
      g.fillStyle = tool() === "brush-water" ? "rgb(0,0,255)" : "rgb(255,0,0)";
      g.beginPath();
      g.arc(x, y, Math.max(3, Math.max(cv.width, cv.height) / 90), 0, 2 * Math.PI);
      g.fill();
      S.brushDirty = true;
      $("brush-apply").disabled = running();
      $("brush-clear").disabled = false;
    };
    cv.addEventListener("pointerdown", (ev) => {
      if (!S.snap || !S.snap.scene.done.segment) { say("the water is not found yet: run Animate first"); return; }
      if (tool().startsWith("brush")) { painting = true; cv.setPointerCapture(ev.pointerId); paint(ev); } else clickHint(ev);
    });
    cv.addEventListener("pointermove", (ev) => { if (painting) paint(ev); });
    cv.addEventListener("pointerup", () => { painting = false; });
    $("brush-clear").addEventListener("click", clearBrush);
    $("brush-apply").addEventListener("click", () => {
      cv.toBlob(async (blob) => {
        try {
          const r = await api(sceneApi("scribble"), { method: "POST", body: blob, headers: { "Content-Type": "image/png" } });
          $("mask-info").textContent = "updating the mask where you painted...";
          render({ ...S.snap, job: r.job });
        } catch (e) { say(String(e.message || e)); }
      }, "image/png");
    });
    $("show-mask").addEventListener("change", (e) => { $("overlay").hidden = !e.target.checked || !S.maskKey; });
  }

  // --- live edit: the viewer in a frame and the controls in a person's words ----------------
  const SW = () => ($("viewer").contentWindow || {}).SW;
  function maybeLoadViewer(sc, busy) {
    // while a fit runs, the view follows its best parameters so far (scene.json): the current
    // best render, live; otherwise it is never reloaded while a job writes the scene
    const job = S.snap.job;
    const follow = busy && job.kind === "animate" && job.stages.fit && job.stages.fit.state === "running" && sc.files["reflection.png"];
    $("viewer-follow").hidden = !follow;
    $("controls").inert = !!follow;
    if (follow && S.viewerReady && sc.params) {
      const sw = SW();
      const pk = JSON.stringify(sc.params);
      if (sw && pk !== S.followKey) { S.followKey = pk; sw.setParams(sc.params); S.base = sw.getParams(); syncControls(); }
    }
    if (!sc.done.segment || (busy && !follow) || (follow && S.viewerKey)) return;
    const f = sc.files;
    const key = [f["mask.png"], f["reflection.png"], f["best.png"]].join("/");
    if (key === S.viewerKey) return;
    S.viewerKey = key;
    S.viewerReady = false;
    const fr = $("viewer");
    fr.onload = async () => {
      const sw = SW();
      if (!sw) return;
      // the viewer's own panel (the 22 raw sliders) is the "Advanced" part (embed=1 hides it)
      fr.contentDocument.body.classList.toggle("advanced", $("advanced").checked);
      try { await sw.ready; } catch (e) { return; }
      setupControls(sw);
      S.viewerReady = true;
      $("edit").hidden = false;
      $("viewer-none").hidden = true;
    };
    // the canvas fills the frame's width; the frame takes the photo's shape
    const aspect = sc.width / sc.height;
    const cssW = fr.clientWidth || Math.max(320, $("edit-panel").clientWidth - 24 - 314);
    fr.style.height = $("advanced").checked ? "" : Math.round(cssW / aspect) + "px";
    const vw = qs.get("vw") || String(Math.min(1280, Math.round(cssW * (window.devicePixelRatio || 1))));
    const vq = { w: vw, embed: "1", v: key };
    if (follow || qs.get("vpaused") === "1") vq.paused = "1"; // (the fit needs the cores more than the view)
    fr.src = url(sceneApi("viewer.html"), vq);
  }
  const COLOUR = ["oc_r", "oc_g", "oc_b"];
  const RGB = ["r", "g", "b"];
  function hex(p) { return "#" + COLOUR.map((k) => Math.round(Math.min(1, Math.max(0, p[k])) * 255).toString(16).padStart(2, "0")).join(""); }
  function fmtV(v) { return Math.abs(v) >= 100 ? v.toFixed(0) : Math.abs(v) >= 10 ? v.toFixed(1) : v.toFixed(2); }
  function syncControls() {
    const sw = SW();
    const p = sw.getParams();
    for (const el of document.querySelectorAll("#controls input[data-p]")) {
      el.value = String(p[el.dataset.p]);
      el.nextElementSibling.textContent = fmtV(p[el.dataset.p]);
    }
    $("c-colour").value = hex(p);
    $("c-bright").value = String(S.light.k);
    $("c-bright").nextElementSibling.textContent = S.light.k.toFixed(2) + "\u00d7";
    $("c-lightdir").value = String(S.light.theta);
    $("c-lightdir").nextElementSibling.textContent = S.light.theta + "\u00b0";
    $("undo").disabled = !S.undo.length;
  }
  function snapshot() { return { params: SW().getParams(), light: { ...S.light } }; }
  let editing = false;
  function beginEdit() { if (!editing) { S.undo.push(snapshot()); if (S.undo.length > 100) S.undo.shift(); editing = true; } }
  function endEdit() { editing = false; $("undo").disabled = !S.undo.length; }
  // brightness scales the light's coefficients; the direction turns its horizontal part (x, z)
  function applyLight() {
    const b = S.base, { k, theta } = S.light, c = Math.cos(theta * Math.PI / 180), s = Math.sin(theta * Math.PI / 180);
    const out = {};
    for (const ch of RGB) {
      const x = b[`sh1x_${ch}`], z = b[`sh1z_${ch}`];
      out[`sh0_${ch}`] = b[`sh0_${ch}`] * k;
      out[`sh1y_${ch}`] = b[`sh1y_${ch}`] * k;
      out[`sh1x_${ch}`] = (x * c - z * s) * k;
      out[`sh1z_${ch}`] = (x * s + z * c) * k;
    }
    SW().setParams(out);
  }
  let controlsBound = false;
  function setupControls(sw) {
    const specs = {};
    for (const s of sw.specs) specs[s.name] = s;
    for (const el of document.querySelectorAll("#controls input[data-p]")) {
      const s = specs[el.dataset.p];
      el.min = String(s.lo); el.max = String(s.hi); el.step = "any";
      el.title = s.doc + (s.unit ? ` (${s.unit})` : "");
    }
    S.base = sw.getParams();
    S.light = { k: 1, theta: 0 };
    S.undo = [];
    S.followKey = null;
    sw.state.placing = $("place-ball").checked;
    const nSets = (S.snap && S.snap.scene.n_sets) || 1;
    $("c-look-row").hidden = nSets < 2;
    $("c-look").max = String(Math.max(1, nSets - 1));
    $("c-look").value = "0";
    syncControls();
    if (controlsBound) return;
    controlsBound = true;
    $("c-look").addEventListener("input", (e) => {
      beginEdit();
      SW().setTimelapse(Number(e.target.value));
      S.base = SW().getParams();
      e.target.nextElementSibling.textContent = Number(e.target.value).toFixed(2);
      syncControls();
    });
    $("c-look").addEventListener("change", endEdit);
    for (const el of document.querySelectorAll("#controls input[data-p]")) {
      el.addEventListener("input", () => { beginEdit(); SW().setParams({ [el.dataset.p]: Number(el.value) }); syncControls(); });
      el.addEventListener("change", endEdit);
    }
    $("c-colour").addEventListener("input", (e) => {
      beginEdit();
      const v = e.target.value;
      SW().setParams({ oc_r: parseInt(v.slice(1, 3), 16) / 255, oc_g: parseInt(v.slice(3, 5), 16) / 255, oc_b: parseInt(v.slice(5, 7), 16) / 255 });
    });
    $("c-colour").addEventListener("change", endEdit);
    $("c-bright").addEventListener("input", (e) => { beginEdit(); S.light.k = Number(e.target.value); applyLight(); syncControls(); });
    $("c-lightdir").addEventListener("input", (e) => { beginEdit(); S.light.theta = Number(e.target.value); applyLight(); syncControls(); });
    $("c-bright").addEventListener("change", endEdit);
    $("c-lightdir").addEventListener("change", endEdit);
    $("undo").addEventListener("click", () => {
      const u = S.undo.pop();
      if (!u) return;
      SW().setParams(u.params);
      S.light = u.light;
      syncControls();
    });
    $("reset").addEventListener("click", () => {
      S.undo.push(snapshot());
      $("viewer").contentDocument.getElementById("reset").click();
      S.light = { k: 1, theta: 0 };
      S.base = SW().getParams();
      syncControls();
    });
    $("place-ball").addEventListener("change", (e) => { const sw2 = SW(); if (sw2) sw2.state.placing = e.target.checked; });
    $("clear-balls").addEventListener("click", () => { const sw2 = SW(); if (sw2) sw2.clearBalls(); });
    $("advanced").addEventListener("change", (e) => {
      const doc = $("viewer").contentDocument;
      if (doc && doc.body) doc.body.classList.toggle("advanced", e.target.checked);
      $("viewer").classList.toggle("advanced", e.target.checked);
      const sc = S.snap && S.snap.scene;
      $("viewer").style.height = e.target.checked || !sc ? "" : Math.round($("viewer").clientWidth * sc.height / sc.width) + "px";
    });
  }

  // --- exports ----------------------------------------------------------------------------
  function offerDownload(fname) {
    const href = url(sceneApi(`file/${fname}`), { download: "1", v: Date.now() });
    const box = $("x-result");
    box.textContent = "";
    const a = document.createElement("a");
    a.href = href;
    a.download = `${S.name}-${fname}`;
    a.textContent = `download ${fname}`;
    a.id = "x-link";
    box.append(a, document.createTextNode(` (also saved as ${S.name}/${fname})`));
    a.click();
  }
  async function exportAs(kind) {
    say("");
    const sw = S.viewerReady ? SW() : null;
    const body = {
      kind, params: sw ? sw.exportJSON() : null, size: $("x-size").value.trim() || null,
      seconds: Number($("x-seconds").value) || null, fps: Number($("x-fps").value) || null, time: Number($("x-time").value) || 0,
    };
    try {
      const r = await api(sceneApi("export"), { json: body });
      if (!r.job) { offerDownload(r.file); return; }
      S.lastExportJob = r.job.id;
      $("x-result").textContent = `writing ${r.job.output}...`;
      $("x-bar").style.width = "0";
      render({ ...S.snap, job: r.job });
    } catch (e) { say(String(e.message || e)); }
  }

  // --- start ------------------------------------------------------------------------------
  async function start() {
    S.info = await api("/api/info");
    $("workspace").textContent = "workspace: " + S.info.workspace;
    const d = S.info.defaults;
    $("budget").value = d.budget_seconds;
    $("x-size").value = d.size || "";
    $("x-seconds").value = d.seconds;
    $("x-fps").value = d.fps;
    bindOpen();
    bindMask();
    $("run").addEventListener("click", runAnimate);
    $("rerun").addEventListener("click", runAnimate);
    $("cancel").addEventListener("click", cancel);
    $("x-video").addEventListener("click", () => exportAs("video"));
    $("x-still").addEventListener("click", () => exportAs("still"));
    $("x-viewer").addEventListener("click", () => exportAs("viewer"));
    $("x-params").addEventListener("click", () => exportAs("params"));
    await loadGallery();
    const m = /scene=([^&]+)/.exec(location.hash);
    const first = m ? decodeURIComponent(m[1]) : S.info.open;
    if (first) await openScene(first).catch((e) => say(String(e.message || e)));
    document.body.dataset.ready = "1";
  }
  start().catch((e) => { document.body.textContent = "stillwave studio: " + (e.message || e); });
})();
