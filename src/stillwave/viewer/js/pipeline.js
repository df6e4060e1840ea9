/* The GPU pipeline: spectrum -> FFT ocean -> mip pyramid -> [collision precompute] -> frame
 * (docs/VIEWER.md, "What the page computes"). SW_VIEWER.openContext sizes the canvas and opens
 * the WebGL2 context; SW_VIEWER.pipeline compiles the programs, allocates the targets and
 * returns the passes, renderFrame and the readbacks. */
"use strict";
SW_VIEWER.MAX_CANVAS = 3840;

// the canvas's size (URL w / h, else the window's room at the device pixel ratio) and its
// WebGL2 context; null (after saying why on the page) when the browser or GPU cannot run it
SW_VIEWER.openContext = function (app) {
  const { qs, aspect, data } = app;
  let w = Number(qs.get("w") || 0), h = Number(qs.get("h") || 0);
  if (w && !h) h = Math.round(w / aspect);
  if (h && !w) w = Math.round(h * aspect);
  if (!w) {
    const dpr = window.devicePixelRatio || 1;
    const availW = Math.max(200, window.innerWidth - 340), availH = Math.max(150, window.innerHeight - 20);
    const cssW = Math.min(availW, availH * aspect);
    w = Math.min(SW_VIEWER.MAX_CANVAS, Math.round(cssW * dpr));
    h = Math.round(w / aspect);
  }
  const canvas = document.getElementById("view");
  canvas.width = w;
  canvas.height = h;
  canvas.style.width = w / (window.devicePixelRatio || 1) + "px";
  const gl = canvas.getContext("webgl2", { antialias: false, alpha: false, depth: true, stencil: false,
    preserveDrawingBuffer: true, premultipliedAlpha: false, powerPreference: "high-performance" });
  if (!gl) { SW_VIEWER.fail("This page needs WebGL2, which this browser does not provide."); return null; }
  const maxTex = gl.getParameter(gl.MAX_TEXTURE_SIZE);
  if (Math.max(data.width, data.height) > maxTex) {
    SW_VIEWER.fail(`The scene's images (${data.width}x${data.height}) exceed this GPU's texture limit (${maxTex}); rebuild with stillwave view --max-size ${maxTex}.`);
    return null;
  }
  if (!gl.getExtension("EXT_color_buffer_float")) { SW_VIEWER.fail("This page needs the WebGL2 extension EXT_color_buffer_float."); return null; }
  const floatLinear = !!gl.getExtension("OES_texture_float_linear");
  return { canvas, gl, outW: w, outH: h, floatLinear };
};

SW_VIEWER.pipeline = function (app) {
  const { gl, data, settings, sets, state, dirty, outW: OUT_W, outH: OUT_H, W, H } = app;
  const SURF_FORMAT = app.floatLinear ? gl.RGBA32F : gl.RGBA16F;

  SW_GLSL.defineConstants(data.constants, data.int_constants);
  const P = {};  // programs
  try {
    for (const name of ["phase", "fft", "fields", "downsample", "precompute", "photoOnly"]) P[name] = SWGL.program(gl, name);
  } catch (e) { SW_VIEWER.fail(String(e.message || e)); throw e; }
  const vao = gl.createVertexArray();
  gl.bindVertexArray(vao);

  // the frame program's compile-time variants, built on first use
  const MODES = { full: 0, precomputed: 1, nowalls: 2 };
  const waterPrograms = {};
  function waterProgram() {
    const grid = state.geometry === "grid" ? 1 : 0;
    const defs = { MODE: MODES[state.mode] ?? 1, BALLS: state.balls.length ? 1 : 0, DEBUG: state.debug | 0, GEOMETRY: grid,
      TIMELAPSE: sets.length > 1 ? 1 : 0 };
    const key = Object.values(defs).join(":");
    if (!waterPrograms[key]) {
      const pr = SWGL.program(gl, "water", defs, grid ? "gridVS" : null);
      if (pr.sizes.uBalls !== undefined && pr.sizes.uBalls !== SW_VIEWER.MAX_BALLS) {
        throw new Error(`the water shader holds ${pr.sizes.uBalls} balls, the page ${SW_VIEWER.MAX_BALLS}`);
      }
      waterPrograms[key] = pr;
    }
    return waterPrograms[key];
  }
  // the projected grid's mesh: one vertex per GRID_SPACING output pixels (vertices come from gl_VertexID)
  const GRID_SPACING = Math.max(1, Number(app.qs.get("grid_px") || 2));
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
  const GRID = settings.grid;
  const LEVELS = Math.round(Math.log2(GRID)) + 1;
  gl.pixelStorei(gl.UNPACK_ALIGNMENT, 1);
  let maskTex = null, boundaryTex = null, MASK_BYTES = null, BOUNDARY = null;
  let photoTex = [], reflTex = [];
  const XI = new Float32Array(SWGL.b64bytes(data.noise).buffer);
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
  const NO_BOUNDARY = 9.0;
  function boundaryMap(mask) {
    const out = new Float32Array(W * H);
    for (let x = 0; x < W; x++) {
      let cur = NO_BOUNDARY;
      for (let y = H - 1; y >= 0; y--) {
        if (SW_VIEWER.isWater(mask[y * W + x])) {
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
  // decodes the mask, photo(s) and reflection texture(s) and derives the boundary map
  async function load() {
    MASK_BYTES = await maskBytes(data.mask);
    BOUNDARY = boundaryMap(MASK_BYTES);
    maskTex = SWGL.texture(gl, W, H, gl.R8, gl.RED, gl.UNSIGNED_BYTE, MASK_BYTES, { filter: gl.LINEAR });
    boundaryTex = SWGL.texture(gl, W, H, gl.R32F, gl.RED, gl.FLOAT, BOUNDARY);
    photoTex = await Promise.all(data.photos.map(imageTexture));
    reflTex = await Promise.all(data.reflections.map(imageTexture));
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

  // ---- passes ------------------------------------------------------------------------------
  function uploadSpectrum() {
    const p = state.params;
    const { h0, kw } = SWSpectrum.initialSpectrum(XI, GRID, p.patch_size, p.windspeed, p.winddir,
      settings.spectrum, settings.loop_seconds);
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
    const T = settings.loop_seconds;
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

  // the <camera> chunk's uniforms (and the view window, output size and march length)
  function cameraUniforms(pr, cam) {
    gl.uniform1f(U(pr, "uCamH"), cam.height);
    gl.uniform1f(U(pr, "uTanHalf"), cam.tanHalf);
    gl.uniform1f(U(pr, "uAspect"), cam.aspect);
    gl.uniform3fv(U(pr, "uCamF"), cam.f);
    gl.uniform3fv(U(pr, "uCamU"), cam.u);
    gl.uniform3fv(U(pr, "uCamR"), cam.r);
    gl.uniform4fv(U(pr, "uWindow"), state.window);
    gl.uniform2f(U(pr, "uOutSize"), OUT_W, OUT_H);
    gl.uniform1i(U(pr, "uSteps"), settings.march_steps);
  }

  function precomputePass() {
    const pr = P.precompute;
    gl.useProgram(pr.p);
    cameraUniforms(pr, SW_VIEWER.camera(state.params, app.aspect));
    SWGL.bindTextures(gl, pr, { uMask: maskTex, uBoundary: boundaryTex });
    draw(hitsFB, BW * 4, BH * 4);
  }

  function framePass() {
    const p = state.params;
    const cam = SW_VIEWER.camera(p, app.aspect);
    const i0 = Math.min(Math.floor(state.tl), photoTex.length - 1), i1 = Math.min(i0 + 1, photoTex.length - 1);
    if (state.geometry === "grid") {
      // the projected grid: first the photo where the grid does not reach
      const bg = P.photoOnly;
      gl.useProgram(bg.p);
      cameraUniforms(bg, cam);
      SWGL.bindTextures(gl, bg, { uPhoto0: photoTex[i0], uPhoto1: photoTex[i1] });
      gl.uniform1f(U(bg, "uBlend"), state.tl - i0);
      draw(null, OUT_W, OUT_H);
    }
    const pr = waterProgram();
    gl.useProgram(pr.p);
    cameraUniforms(pr, cam);
    SWGL.bindTextures(gl, pr, { uSurfA: surfA, uSurfB: surfB, uMask: maskTex, uBoundary: boundaryTex, uHits: hitsTex,
      uPhoto0: photoTex[i0], uPhoto1: photoTex[i1], uRefl0: reflTex[i0], uRefl1: reflTex[i1] });
    gl.uniform1f(U(pr, "uBlend"), state.tl - i0);
    gl.uniform1f(U(pr, "uPix"), 2.0 * cam.tanHalf * (state.window[3] - state.window[1]) / OUT_H);
    gl.uniform1f(U(pr, "uPatch"), p.patch_size);
    gl.uniform1f(U(pr, "uGrid"), GRID);
    gl.uniform1f(U(pr, "uTopLevel"), LEVELS - 1);
    gl.uniform1f(U(pr, "uLambda"), p.choppiness);
    gl.uniform1f(U(pr, "uLodBias"), settings.lod_bias || 0.0);
    const sh = [];
    for (const row of ["sh0", "sh1z", "sh1x", "sh1y"]) for (const c of "rgb") sh.push(p[`${row}_${c}`]);
    gl.uniform3fv(U(pr, "uSH"), sh);
    gl.uniform3f(U(pr, "uOC"), p.oc_r, p.oc_g, p.oc_b);
    gl.uniform1i(U(pr, "uFresnel"), settings.fresnel === "schlick" ? 1 : 0);
    const MAX_BALLS = SW_VIEWER.MAX_BALLS;
    const nb = Math.min(state.balls.length, MAX_BALLS);
    gl.uniform1i(U(pr, "uBallCount"), nb);
    gl.uniform1i(U(pr, "uBallRefraction"), state.ballRefraction ? 1 : 0);
    gl.uniform1i(U(pr, "uBallReflection"), state.ballReflection ? 1 : 0);
    if (nb) {
      const b = [], c = [];
      for (const ball of state.balls.slice(0, MAX_BALLS)) {
        b.push(ball.x, ball.z, ball.radius, 0);
        c.push(...SW_VIEWER.hexColor(ball.color));
      }
      while (b.length < 4 * MAX_BALLS) b.push(0);
      while (c.length < 3 * MAX_BALLS) c.push(0);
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

  // ---- one frame ---------------------------------------------------------------------------
  const timings = { spectrum: 0, ocean: 0, precompute: 0, frame: 0 };
  // sync: wait for the GPU after each stage (the timings then measure it, not the submission)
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

  // the frame as top-down RGB bytes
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
    return rgb;
  }

  return {
    load, renderFrame, readPixels, timings,
    mask: () => MASK_BYTES,        // the decoded mask (row 0 = top), after load()
    boundary: () => BOUNDARY,      // the boundary map (float32, row 0 = top), after load()
  };
};
