/* The viewer application: GPU pipeline (spectrum -> FFT ocean -> pyramid -> [precompute] -> frame),
 * the controls generated from the Python parameter definition, and the page's test/bench API
 * (window.SW). Conventions: docs/RENDERER.md; this page: docs/VIEWER.md. */
"use strict";
(function () {
  const DATA = JSON.parse(document.getElementById("sw-data").textContent);
  const SPECS = DATA.specs;
  const QS = new URLSearchParams(location.search);
  const SETTINGS = { ...DATA.settings };
  if (QS.get("steps")) SETTINGS.march_steps = Math.max(1, Math.min(512, Number(QS.get("steps"))));
  const GEOMETRY = SPECS.filter((s) => s.geometry).map((s) => s.name);
  const WAVE_NAMES = ["windspeed", "winddir", "patch_size"];   // change the initial spectrum
  const CAMERA_NAMES = ["height", "angle", "fov"];              // change the precompute
  const ZOOM_STEP = 1.15, MIN_WINDOW = 1 / 32;
  const MAX_CANVAS = 3840;
  const EXPORT_FORMAT = DATA.export_format;

  const errorBox = document.getElementById("error");
  function fail(msg) {
    errorBox.textContent = msg;
    errorBox.hidden = false;
  }

  // ---- parameters -------------------------------------------------------------------------
  function median(a) {
    const s = [...a].sort((x, y) => x - y);
    const m = s.length >> 1;
    return s.length % 2 ? s[m] : 0.5 * (s[m - 1] + s[m]);
  }
  const SETS = DATA.sets;
  // time-lapse (paper §6): median wave and camera parameters, interpolated colours and light
  const MEDIAN_GEOMETRY = {};
  for (const n of GEOMETRY) MEDIAN_GEOMETRY[n] = median(SETS.map((s) => s[n]));
  function fittedAt(tl) {
    const i0 = Math.min(Math.floor(tl), SETS.length - 1), i1 = Math.min(i0 + 1, SETS.length - 1), f = tl - i0;
    const out = {};
    for (const s of SPECS) {
      if (SETS.length > 1 && s.geometry) out[s.name] = MEDIAN_GEOMETRY[s.name];
      else out[s.name] = SETS[i0][s.name] * (1 - f) + SETS[i1][s.name] * f;
    }
    return out;
  }

  const state = {
    params: fittedAt(0),
    time: Number(QS.get("t") || 0),
    playing: QS.get("paused") !== "1",
    speed: 1.0,
    mode: QS.get("mode") || SETTINGS.mode,
    geometry: QS.get("geometry") || "pixel",   // "pixel": per-pixel intersection; "grid": projected grid
    window: [0, 0, 1, 1],
    balls: [],
    // the ball controls' initial values live once, in the page's markup
    ball: { radius: Number(document.getElementById("ball-radius").value), color: document.getElementById("ball-color").value },
    placing: false,
    ballRefraction: true,
    ballReflection: true,
    tl: 0,
    frames: 0,
  };
  const dirty = { spectrum: true, precompute: true, frame: true };

  // ---- canvas and context ------------------------------------------------------------------
  const canvas = document.getElementById("view");
  const aspect = DATA.width / DATA.height;
  function canvasSize() {
    let w = Number(QS.get("w") || 0), h = Number(QS.get("h") || 0);
    if (w && !h) h = Math.round(w / aspect);
    if (h && !w) w = Math.round(h * aspect);
    if (!w) {
      const dpr = window.devicePixelRatio || 1;
      const availW = Math.max(200, window.innerWidth - 340), availH = Math.max(150, window.innerHeight - 20);
      const cssW = Math.min(availW, availH * aspect);
      w = Math.min(MAX_CANVAS, Math.round(cssW * dpr));
      h = Math.round(w / aspect);
    }
    return [w, h];
  }
  const [OUT_W, OUT_H] = canvasSize();
  canvas.width = OUT_W;
  canvas.height = OUT_H;
  canvas.style.width = OUT_W / (window.devicePixelRatio || 1) + "px";
  const gl = canvas.getContext("webgl2", { antialias: false, alpha: false, depth: true, stencil: false,
    preserveDrawingBuffer: true, premultipliedAlpha: false, powerPreference: "high-performance" });
  if (!gl) { fail("This page needs WebGL2, which this browser does not provide."); return; }
  const maxTex = gl.getParameter(gl.MAX_TEXTURE_SIZE);
  if (Math.max(DATA.width, DATA.height) > maxTex) {
    fail(`The scene's images (${DATA.width}x${DATA.height}) exceed this GPU's texture limit (${maxTex}); rebuild with stillwave view --max-size ${maxTex}.`);
    return;
  }
  if (!gl.getExtension("EXT_color_buffer_float")) { fail("This page needs the WebGL2 extension EXT_color_buffer_float."); return; }
  const floatLinear = !!gl.getExtension("OES_texture_float_linear");
  const SURF_FORMAT = floatLinear ? gl.RGBA32F : gl.RGBA16F;

  SW_GLSL.defineConstants(DATA.constants, DATA.int_constants);
  let P;  // programs
  try {
    P = {};
    for (const name of ["phase", "fft", "fields", "downsample", "precompute", "photoOnly"]) P[name] = SWGL.program(gl, name);
  } catch (e) { fail(String(e.message || e)); throw e; }
  const vao = gl.createVertexArray();
  gl.bindVertexArray(vao);

  // the frame program's compile-time variants, built on first use
  const MODES = { full: 0, precomputed: 1, nowalls: 2 };
  const waterPrograms = {};
  function waterProgram() {
    const grid = state.geometry === "grid" ? 1 : 0;
    const defs = { MODE: MODES[state.mode] ?? 1, BALLS: state.balls.length ? 1 : 0, DEBUG: state.debug | 0, GEOMETRY: grid,
      TIMELAPSE: SETS.length > 1 ? 1 : 0 };
    const key = Object.values(defs).join(":");
    if (!waterPrograms[key]) {
      waterPrograms[key] = SWGL.program(gl, "water", defs, grid ? "gridVS" : null);
    }
    return waterPrograms[key];
  }
  // the projected grid's mesh: one vertex per GRID_SPACING output pixels (vertices come from gl_VertexID)
  const GRID_SPACING = Math.max(1, Number(QS.get("grid_px") || 2));
  const GRID_MARGIN = 0.15;  // of the frame, on each side
  const GRID_MARGIN_PX = [Math.ceil(GRID_MARGIN * OUT_W), Math.ceil(GRID_MARGIN * OUT_H)];
  const GRID_CELLS = [Math.ceil((OUT_W + 2 * GRID_MARGIN_PX[0]) / GRID_SPACING),
                      Math.ceil((OUT_H + 2 * GRID_MARGIN_PX[1]) / GRID_SPACING)];
  let gridIndexCount = 0;
  const gridIndices = gl.createBuffer();
  function buildGridMesh() {
    const cols = GRID_CELLS[0] + 1, n = GRID_CELLS[0] * GRID_CELLS[1] * 6;
    const idx = new Uint32Array(n);
    let k = 0;
    for (let y = 0; y < GRID_CELLS[1]; y++) {
      for (let x = 0; x < GRID_CELLS[0]; x++) {
        const a = y * cols + x, b = a + 1, c = a + cols, d = c + 1;
        idx[k++] = a; idx[k++] = c; idx[k++] = b; idx[k++] = b; idx[k++] = c; idx[k++] = d;
      }
    }
    gl.bindBuffer(gl.ELEMENT_ARRAY_BUFFER, gridIndices);
    gl.bufferData(gl.ELEMENT_ARRAY_BUFFER, idx, gl.STATIC_DRAW);
    gridIndexCount = n;
  }
  function U(prog, name) { const l = prog.loc[name]; return l === undefined ? null : l; }
  function draw(fb, w, h) {
    gl.bindFramebuffer(gl.FRAMEBUFFER, fb);
    gl.viewport(0, 0, w, h);
    gl.drawArrays(gl.TRIANGLES, 0, 3);
  }

  // ---- scene textures ----------------------------------------------------------------------
  const W = DATA.width, H = DATA.height, GRID = SETTINGS.grid;
  const LEVELS = Math.round(Math.log2(GRID)) + 1;
  gl.pixelStorei(gl.UNPACK_ALIGNMENT, 1);
  let maskTex = null, boundaryTex = null, MASK_BYTES = null, BOUNDARY = null;
  const XI = new Float32Array(SWGL.b64bytes(DATA.noise).buffer);
  // the mask's bytes, exactly: decode the PNG into a texture and read it back
  async function maskBytes(uri) {
    const t = await imageTexture(uri);
    const fb = SWGL.framebuffer(gl, [t]);
    const px = new Uint8Array(W * H * 4);
    gl.bindFramebuffer(gl.FRAMEBUFFER, fb);
    gl.readPixels(0, 0, W, H, gl.RGBA, gl.UNSIGNED_BYTE, px);
    gl.bindFramebuffer(gl.FRAMEBUFFER, null);
    gl.deleteFramebuffer(fb);
    gl.deleteTexture(t);
    const out = new Uint8Array(W * H);
    for (let i = 0; i < W * H; i++) out[i] = px[4 * i];  // texture row 0 = the image's top row
    return out;
  }
  // stillwave.render.camera.boundary_map: for each non-water pixel, the NDC y of the top edge of
  // the water below it in its column (the wall proxy's footing); NO_BOUNDARY elsewhere
  const NO_BOUNDARY = 9.0, MASK_THRESHOLD = 128;
  function boundaryMap(mask) {
    const out = new Float32Array(W * H);
    for (let x = 0; x < W; x++) {
      let cur = NO_BOUNDARY;
      for (let y = H - 1; y >= 0; y--) {
        if (mask[y * W + x] >= MASK_THRESHOLD) {
          out[y * W + x] = NO_BOUNDARY;
          cur = 1.0 - 2.0 * (y / H);
        } else {
          out[y * W + x] = cur;
        }
      }
    }
    return out;
  }
  async function imageTexture(uri) {
    const bytes = SWGL.b64bytes(uri.slice(uri.indexOf(",") + 1));
    const mime = uri.slice(5, uri.indexOf(";"));
    const bmp = await createImageBitmap(new Blob([bytes], { type: mime }),
      { colorSpaceConversion: "none", premultiplyAlpha: "none", imageOrientation: "none" });
    const t = SWGL.texture(gl, bmp.width, bmp.height, gl.RGBA8, gl.RGBA, gl.UNSIGNED_BYTE, null, { filter: gl.LINEAR });
    gl.pixelStorei(gl.UNPACK_FLIP_Y_WEBGL, false);
    gl.pixelStorei(gl.UNPACK_PREMULTIPLY_ALPHA_WEBGL, false);
    gl.pixelStorei(gl.UNPACK_COLORSPACE_CONVERSION_WEBGL, gl.NONE);
    gl.texSubImage2D(gl.TEXTURE_2D, 0, 0, 0, gl.RGBA, gl.UNSIGNED_BYTE, bmp);
    bmp.close();
    return t;
  }

  // ---- ocean targets -----------------------------------------------------------------------
  const f32 = (opts) => SWGL.texture(gl, GRID, GRID, gl.RGBA32F, gl.RGBA, gl.FLOAT, null, opts);
  const h0Tex = f32(), kwTex = f32();
  const ping = [[f32(), f32()], [f32(), f32()]];
  const pingFB = ping.map((pair) => SWGL.framebuffer(gl, pair));
  const surfOpts = { levels: LEVELS, filter: gl.LINEAR, minFilter: gl.LINEAR_MIPMAP_LINEAR, wrap: gl.REPEAT };
  const surfA = SWGL.texture(gl, GRID, GRID, SURF_FORMAT, gl.RGBA, gl.FLOAT, null, surfOpts);
  const surfB = SWGL.texture(gl, GRID, GRID, SURF_FORMAT, gl.RGBA, gl.FLOAT, null, surfOpts);
  const surfFB = [];
  for (let l = 0; l < LEVELS; l++) surfFB.push(SWGL.framebuffer(gl, [surfA, surfB], l));
  function setLevels(base, max) {
    for (const t of [surfA, surfB]) {
      gl.bindTexture(gl.TEXTURE_2D, t);
      gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_BASE_LEVEL, base);
      gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MAX_LEVEL, max);
    }
  }

  // precomputed collisions: one texel per (4x4 block, direction)
  const BW = Math.ceil(OUT_W / 4), BH = Math.ceil(OUT_H / 4);
  const hitsTex = SWGL.texture(gl, BW * 4, BH * 4, gl.RGBA32F, gl.RGBA, gl.FLOAT, null);
  const hitsFB = SWGL.framebuffer(gl, [hitsTex]);

  function uploadSpectrum() {
    const p = state.params;
    const { h0, kw } = SWSpectrum.initialSpectrum(XI, GRID, p.patch_size, p.windspeed, p.winddir,
      SETTINGS.spectrum, SETTINGS.loop_seconds);
    for (const [t, a] of [[h0Tex, h0], [kwTex, kw]]) {
      gl.bindTexture(gl.TEXTURE_2D, t);
      gl.texSubImage2D(gl.TEXTURE_2D, 0, 0, 0, GRID, GRID, gl.RGBA, gl.FLOAT, a);
    }
  }

  function oceanPass() {
    const p = state.params;
    let pr = P.phase;
    gl.useProgram(pr.p);
    SWGL.bindTextures(gl, pr, { uH0: h0Tex, uKW: kwTex });
    const T = SETTINGS.loop_seconds;
    gl.uniform1f(U(pr, "uTimeFrac"), ((state.time % T) + T) % T / T);
    draw(pingFB[0], GRID, GRID);
    pr = P.fft;
    gl.useProgram(pr.p);
    gl.uniform1i(U(pr, "uN"), GRID);
    let src = 0;
    for (const horiz of [1, 0]) {
      gl.uniform1i(U(pr, "uHorizontal"), horiz);
      for (let sub = 2; sub <= GRID; sub *= 2) {
        gl.uniform1i(U(pr, "uSub"), sub);
        SWGL.bindTextures(gl, pr, { uIn0: ping[src][0], uIn1: ping[src][1] });
        draw(pingFB[1 - src], GRID, GRID);
        src = 1 - src;
      }
    }
    pr = P.fields;
    gl.useProgram(pr.p);
    gl.uniform1f(U(pr, "uLambda"), p.choppiness);
    setLevels(0, LEVELS - 1);
    SWGL.bindTextures(gl, pr, { uAB: ping[src][0], uCD: ping[src][1] });
    draw(surfFB[0], GRID, GRID);
    pr = P.downsample;
    gl.useProgram(pr.p);
    for (let l = 1; l < LEVELS; l++) {
      setLevels(l - 1, l - 1);  // sample only the finer level: no feedback loop
      SWGL.bindTextures(gl, pr, { uSrcA: surfA, uSrcB: surfB });
      draw(surfFB[l], GRID >> l, GRID >> l);
    }
    setLevels(0, LEVELS - 1);
  }

  // right = normalize(f x (0, 1, 0)), as three.js's lookAt and stillwave.render.camera
  function cameraRight(f) {
    const r = [-f[2], 0, f[0]];
    const n = Math.hypot(r[0], r[2]);
    return [r[0] / n, 0, r[2] / n];
  }
  function cameraUniforms(pr) {
    const p = state.params;
    const a = p.angle * Math.PI / 180;
    const f = [0, -Math.cos(a), Math.sin(a)], u = [0, Math.sin(a), Math.cos(a)];
    const r = cameraRight(f);
    gl.uniform1f(U(pr, "uCamH"), p.height);
    gl.uniform1f(U(pr, "uTanHalf"), Math.tan(p.fov * Math.PI / 360));
    gl.uniform1f(U(pr, "uAspect"), aspect);
    gl.uniform3fv(U(pr, "uCamF"), f);
    gl.uniform3fv(U(pr, "uCamU"), u);
    gl.uniform3fv(U(pr, "uCamR"), r);
    gl.uniform4fv(U(pr, "uWindow"), state.window);
    gl.uniform2f(U(pr, "uOutSize"), OUT_W, OUT_H);
    gl.uniform1i(U(pr, "uSteps"), SETTINGS.march_steps);
  }

  function precomputePass() {
    const pr = P.precompute;
    gl.useProgram(pr.p);
    cameraUniforms(pr);
    SWGL.bindTextures(gl, pr, { uMask: maskTex, uBoundary: boundaryTex });
    draw(hitsFB, BW * 4, BH * 4);
  }

  let photoTex = [], reflTex = [];
  function framePass() {
    const p = state.params;
    const i0 = Math.min(Math.floor(state.tl), photoTex.length - 1), i1 = Math.min(i0 + 1, photoTex.length - 1);
    if (state.geometry === "grid") {
      // the projected grid: first the photo where the grid does not reach
      const bg = P.photoOnly;
      gl.useProgram(bg.p);
      cameraUniforms(bg);
      SWGL.bindTextures(gl, bg, { uPhoto0: photoTex[i0], uPhoto1: photoTex[i1] });
      gl.uniform1f(U(bg, "uBlend"), state.tl - i0);
      draw(null, OUT_W, OUT_H);
    }
    const pr = waterProgram();
    gl.useProgram(pr.p);
    cameraUniforms(pr);
    SWGL.bindTextures(gl, pr, { uSurfA: surfA, uSurfB: surfB, uMask: maskTex, uBoundary: boundaryTex, uHits: hitsTex,
      uPhoto0: photoTex[i0], uPhoto1: photoTex[i1], uRefl0: reflTex[i0], uRefl1: reflTex[i1] });
    gl.uniform1f(U(pr, "uBlend"), state.tl - i0);
    gl.uniform1f(U(pr, "uPix"), 2.0 * Math.tan(p.fov * Math.PI / 360) * (state.window[3] - state.window[1]) / OUT_H);
    gl.uniform1f(U(pr, "uPatch"), p.patch_size);
    gl.uniform1f(U(pr, "uGrid"), GRID);
    gl.uniform1f(U(pr, "uTopLevel"), LEVELS - 1);
    gl.uniform1f(U(pr, "uLambda"), p.choppiness);
    gl.uniform1f(U(pr, "uLodBias"), SETTINGS.lod_bias || 0.0);
    const sh = [];
    for (const row of ["sh0", "sh1z", "sh1x", "sh1y"]) for (const c of "rgb") sh.push(p[`${row}_${c}`]);
    gl.uniform3fv(U(pr, "uSH"), sh);
    gl.uniform3f(U(pr, "uOC"), p.oc_r, p.oc_g, p.oc_b);
    gl.uniform1i(U(pr, "uFresnel"), SETTINGS.fresnel === "schlick" ? 1 : 0);
    const nb = Math.min(state.balls.length, 8);
    gl.uniform1i(U(pr, "uBallCount"), nb);
    gl.uniform1i(U(pr, "uBallRefraction"), state.ballRefraction ? 1 : 0);
    gl.uniform1i(U(pr, "uBallReflection"), state.ballReflection ? 1 : 0);
    if (nb) {
      const b = [], c = [];
      for (const ball of state.balls.slice(0, 8)) {
        b.push(ball.x, ball.z, ball.radius, 0);
        c.push(...hexColor(ball.color));
      }
      while (b.length < 32) b.push(0);
      while (c.length < 24) c.push(0);
      gl.uniform4fv(U(pr, "uBalls"), b);
      gl.uniform3fv(U(pr, "uBallColor"), c);
    }
    if (state.geometry !== "grid") {
      draw(null, OUT_W, OUT_H);
      return;
    }
    gl.uniform2f(U(pr, "uGridCells"), GRID_CELLS[0], GRID_CELLS[1]);
    gl.uniform1f(U(pr, "uGridSpacing"), GRID_SPACING);
    gl.uniform2f(U(pr, "uGridMargin"), GRID_MARGIN_PX[0], GRID_MARGIN_PX[1]);
    if (!gridIndexCount) buildGridMesh();
    gl.enable(gl.DEPTH_TEST);
    gl.depthFunc(gl.LESS);
    gl.clear(gl.DEPTH_BUFFER_BIT);
    gl.bindBuffer(gl.ELEMENT_ARRAY_BUFFER, gridIndices);
    gl.drawElements(gl.TRIANGLES, gridIndexCount, gl.UNSIGNED_INT, 0);
    gl.disable(gl.DEPTH_TEST);
  }

  const timings = { spectrum: 0, ocean: 0, precompute: 0, frame: 0 };
  function renderFrame(sync = false) {
    const t0 = performance.now();
    if (dirty.spectrum) {
      uploadSpectrum();
      dirty.spectrum = false;
      timings.spectrum = performance.now() - t0;
    }
    const t1 = performance.now();
    oceanPass();
    if (sync) syncGPU();
    const t2 = performance.now();
    // dirty.precompute: the collisions must be recomputed before the next precomputed frame
    if (dirty.precompute && state.mode === "precomputed") {
      precomputePass();
      if (sync) syncGPU();
      timings.precompute = performance.now() - t2;
      dirty.precompute = false;
    }
    const t3 = performance.now();
    framePass();
    if (sync) syncGPU();
    const t4 = performance.now();
    timings.ocean = t2 - t1;
    timings.frame = t4 - t3;
    dirty.frame = false;
    state.frames++;
  }
  const syncPixel = new Uint8Array(4);
  function syncGPU() {
    gl.bindFramebuffer(gl.FRAMEBUFFER, null);
    gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, syncPixel);
  }

  function hexColor(h) {
    const v = parseInt(h.slice(1), 16);
    return [(v >> 16 & 255) / 255, (v >> 8 & 255) / 255, (v & 255) / 255];
  }

  // ---- controls ----------------------------------------------------------------------------
  const sliders = {};
  function fmt(v) { return Math.abs(v) >= 100 ? v.toFixed(1) : v.toFixed(3); }
  function buildControls() {
    const box = document.getElementById("params");
    const groups = {};
    for (const s of SPECS) {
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
    for (const s of SPECS) {
      sliders[s.name].input.value = String(state.params[s.name]);
      sliders[s.name].out.textContent = fmt(state.params[s.name]);
    }
  }
  function setParam(name, v) {
    const s = SPECS.find((x) => x.name === name);
    if (!s) throw new Error(`unknown parameter ${name}`);
    v = Math.min(s.hi, Math.max(s.lo, Number(v)));
    if (state.params[name] === v) return;
    state.params[name] = v;
    if (WAVE_NAMES.includes(name)) dirty.spectrum = true;
    if (CAMERA_NAMES.includes(name)) { dirty.precompute = true; }
    dirty.frame = true;
  }
  function setParams(obj) {
    for (const [k, v] of Object.entries(obj)) setParam(k, v);
    syncSliders();
  }
  function exportJSON() {
    const set = {};
    for (const s of SPECS) set[s.name] = state.params[s.name];
    return JSON.stringify({ format: EXPORT_FORMAT, version: 1, sets: [set] }, null, 2);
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
    renderFrame();
    return canvas.toDataURL("image/png");
  }
  function setWindow(w) {
    let [x0, y0, x1, y1] = w;
    let s = Math.min(1, Math.max(MIN_WINDOW, Math.max(x1 - x0, y1 - y0)));
    let cx = 0.5 * (x0 + x1), cy = 0.5 * (y0 + y1);
    cx = Math.min(1 - s / 2, Math.max(s / 2, cx));
    cy = Math.min(1 - s / 2, Math.max(s / 2, cy));
    state.window = [cx - s / 2, cy - s / 2, cx + s / 2, cy + s / 2];
    dirty.precompute = true;
    dirty.frame = true;
  }
  function canvasUV(ev) {
    const r = canvas.getBoundingClientRect();
    const fx = (ev.clientX - r.left) / r.width, fy = (ev.clientY - r.top) / r.height;
    const w = state.window;
    return [w[0] + fx * (w[2] - w[0]), w[1] + fy * (w[3] - w[1])];
  }
  // a ball anchored where the camera ray through (u, v) meets the water plane; false if not water
  function addBall(u, v, radius, color) {
    const ix = Math.min(W - 1, Math.max(0, Math.floor(u * W))), iy = Math.min(H - 1, Math.max(0, Math.floor(v * H)));
    if (MASK_BYTES[iy * W + ix] < 128) return false;
    const p = state.params, a = p.angle * Math.PI / 180, th = Math.tan(p.fov * Math.PI / 360);
    const x = (2 * u - 1) * th * aspect, y = (1 - 2 * v) * th;
    const f = [0, -Math.cos(a), Math.sin(a)], up = [0, Math.sin(a), Math.cos(a)], r = cameraRight(f);
    const d = [0, 1, 2].map((k) => f[k] + x * r[k] + y * up[k]);
    if (d[1] >= -1e-4) return false;
    const t = p.height / -d[1];
    state.balls.push({ x: t * d[0], z: t * d[2], radius: radius ?? state.ball.radius, color: color ?? state.ball.color });
    if (state.balls.length > 8) state.balls.shift();
    dirty.frame = true;
    return true;
  }
  function bindUI() {
    const $ = (id) => document.getElementById(id);
    $("play").addEventListener("click", () => { state.playing = !state.playing; updatePlay(); });
    $("speed").addEventListener("input", (e) => { state.speed = Number(e.target.value); $("speed-out").textContent = state.speed.toFixed(2) + "x"; });
    $("reset").addEventListener("click", () => { state.params = fittedAt(state.tl); dirty.spectrum = dirty.precompute = dirty.frame = true; syncSliders(); });
    $("export").addEventListener("click", () => {
      download("stillwave-params.json", URL.createObjectURL(new Blob([exportJSON() + "\n"], { type: "application/json" })));
    });
    $("screenshot").addEventListener("click", () => download("stillwave-frame.png", screenshotDataURL()));
    $("geometry").value = state.geometry;
    $("geometry").addEventListener("change", (e) => { state.geometry = e.target.value; dirty.frame = true; });
    $("mode").value = state.mode;
    $("mode").addEventListener("change", (e) => { state.mode = e.target.value; dirty.precompute = dirty.frame = true; });
    $("view-reset").addEventListener("click", () => setWindow([0, 0, 1, 1]));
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
    $("clear-balls").addEventListener("click", () => { state.balls = []; dirty.frame = true; });
    if (SETS.length > 1) {
      const tl = $("timelapse");
      $("timelapse-box").hidden = false;
      tl.max = String(SETS.length - 1);
      tl.addEventListener("input", () => setTimelapse(Number(tl.value)));
    }
    let drag = null;
    canvas.addEventListener("mousedown", (e) => { drag = { x: e.clientX, y: e.clientY, w: state.window.slice(), moved: false }; });
    window.addEventListener("mousemove", (e) => {
      if (!drag) return;
      const r = canvas.getBoundingClientRect();
      const dx = (e.clientX - drag.x) / r.width, dy = (e.clientY - drag.y) / r.height;
      if (Math.abs(e.clientX - drag.x) + Math.abs(e.clientY - drag.y) > 3) drag.moved = true;
      if (!drag.moved) return;
      const s = drag.w[2] - drag.w[0];
      setWindow([drag.w[0] - dx * s, drag.w[1] - dy * s, drag.w[2] - dx * s, drag.w[3] - dy * s]);
    });
    window.addEventListener("mouseup", (e) => {
      if (drag && !drag.moved && state.placing) {
        const [u, v] = canvasUV(e);
        if (!addBall(u, v)) status("a ball goes on the water: click inside the mask");
      }
      drag = null;
    });
    window.addEventListener("keydown", (e) => {
      if (e.code === "Space" && e.target === document.body) { e.preventDefault(); state.playing = !state.playing; updatePlay(); }
    });
    canvas.addEventListener("webglcontextlost", (e) => { e.preventDefault(); fail("The GPU context was lost; reload the page."); });
    canvas.addEventListener("wheel", (e) => {
      e.preventDefault();
      const [u, v] = canvasUV(e);
      const k = e.deltaY > 0 ? ZOOM_STEP : 1 / ZOOM_STEP;
      const w = state.window;
      setWindow([u + (w[0] - u) * k, v + (w[1] - v) * k, u + (w[2] - u) * k, v + (w[3] - v) * k]);
    }, { passive: false });
    updatePlay();
  }
  function setTimelapse(s) {
    state.tl = Math.min(SETS.length - 1, Math.max(0, s));
    const f = fittedAt(state.tl);
    for (const sp of SPECS) if (!sp.geometry) state.params[sp.name] = f[sp.name];
    syncSliders();
    dirty.frame = true;
  }
  function updatePlay() { document.getElementById("play").textContent = state.playing ? "pause" : "play"; }
  function status(msg) { document.getElementById("status").textContent = msg; }

  // ---- loop --------------------------------------------------------------------------------
  let last = null;
  function tick(now) {
    if (last !== null && state.playing) {
      state.time = (state.time + (now - last) / 1000 * state.speed) % SETTINGS.loop_seconds;
      dirty.frame = true;
    }
    last = now;
    if (dirty.frame || dirty.spectrum) renderFrame();
    if (state.frames % 15 === 0) {
      document.getElementById("clock").textContent = `t = ${state.time.toFixed(2)} s / ${SETTINGS.loop_seconds} s`;
    }
    requestAnimationFrame(tick);
  }

  // ---- page API (tests, bench) -------------------------------------------------------------
  function readPixels() {
    const px = new Uint8Array(OUT_W * OUT_H * 4);
    gl.bindFramebuffer(gl.FRAMEBUFFER, null);
    gl.readPixels(0, 0, OUT_W, OUT_H, gl.RGBA, gl.UNSIGNED_BYTE, px);
    const rgb = new Uint8Array(OUT_W * OUT_H * 3);
    for (let j = 0; j < OUT_H; j++) {
      const src = (OUT_H - 1 - j) * OUT_W * 4;
      for (let i = 0; i < OUT_W; i++) {
        rgb.set(px.subarray(src + i * 4, src + i * 4 + 3), (j * OUT_W + i) * 3);
      }
    }
    return b64(rgb);
  }
  function b64(bytes) {
    let s = "";
    for (let i = 0; i < bytes.length; i += 8192) s += String.fromCharCode.apply(null, bytes.subarray(i, i + 8192));
    return btoa(s);
  }
  // n synchronised frames; returns the mean times. Changing the mode re-runs the precompute in
  // an untimed warm-up frame (also run when warm is true).
  function timeFrames(n, mode, warm = true) {
    if (mode && mode !== state.mode) { state.mode = mode; dirty.precompute = true; warm = true; }
    if (warm || (dirty.precompute && state.mode === "precomputed") || dirty.spectrum) renderFrame(true);
    const t0 = performance.now();
    const acc = { ocean: 0, frame: 0 };
    for (let i = 0; i < n; i++) {
      state.time += 1 / 60;
      renderFrame(true);
      acc.ocean += timings.ocean; acc.frame += timings.frame;
    }
    const total = (performance.now() - t0) / n;
    return { ms_per_frame: total, ms_ocean: acc.ocean / n, ms_shading: acc.frame / n, ms_precompute: timings.precompute };
  }

  const ready = (async () => {
    MASK_BYTES = await maskBytes(DATA.mask);
    BOUNDARY = boundaryMap(MASK_BYTES);
    maskTex = SWGL.texture(gl, W, H, gl.R8, gl.RED, gl.UNSIGNED_BYTE, MASK_BYTES, { filter: gl.LINEAR });
    boundaryTex = SWGL.texture(gl, W, H, gl.R32F, gl.RED, gl.FLOAT, BOUNDARY);
    photoTex = await Promise.all(DATA.photos.map(imageTexture));
    reflTex = await Promise.all(DATA.reflections.map(imageTexture));
    buildControls();
    bindUI();
    renderFrame();
    requestAnimationFrame(tick);
    const err = gl.getError();
    if (err) console.error(`WebGL error 0x${err.toString(16)} after the first frame`);
    return { width: OUT_W, height: OUT_H, floatLinear };
  })();
  ready.catch((e) => fail(String(e && e.message || e)));

  window.SW = {
    ready, state, specs: SPECS, settings: SETTINGS,
    setParams, getParams: () => ({ ...state.params }), exportJSON, screenshotDataURL,
    setTime: (t) => { state.time = t; dirty.frame = true; },
    pause: () => { state.playing = false; updatePlay(); },
    play: () => { state.playing = true; updatePlay(); },
    setMode: (m) => { state.mode = m; dirty.precompute = dirty.frame = true; },
    setGeometry: (g) => { state.geometry = g; dirty.frame = true; },
    setWindow, addBall, clearBalls: () => { state.balls = []; dirty.frame = true; }, setTimelapse,
    renderAt: (t) => { state.time = t; renderFrame(true); return { ...timings }; },
    readPixels, timeFrames, timings, glError: () => gl.getError(),
    // the one-off cost of a view change: the collision precompute, synchronised (ms)
    measurePrecompute: () => { dirty.precompute = true; renderFrame(true); return timings.precompute; },
    maskAndBoundary: () => ({ mask: b64(MASK_BYTES), boundary: b64(new Uint8Array(BOUNDARY.buffer)) }),
  };
})();
