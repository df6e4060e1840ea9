/* Mouse and keyboard on the canvas: zoom (wheel, about the cursor), pan (drag), a click places a
 * beach ball (when "click on the water to place" is ticked), space plays / pauses. The view
 * window (x0, y0, x1, y1) is a part of the full frame, as render_frame's window= is. */
"use strict";
SW_VIEWER.ZOOM_STEP = 1.15;
SW_VIEWER.MIN_WINDOW = 1 / 32;

SW_VIEWER.input = function (app) {
  const { state, dirty, canvas, W, H } = app;
  // the view window: square (in frame units) about w's centre, MIN_WINDOW..1 wide, inside the frame
  function setWindow(w) {
    let [x0, y0, x1, y1] = w;
    let s = Math.min(1, Math.max(SW_VIEWER.MIN_WINDOW, Math.max(x1 - x0, y1 - y0)));
    let cx = 0.5 * (x0 + x1), cy = 0.5 * (y0 + y1);
    cx = Math.min(1 - s / 2, Math.max(s / 2, cx));
    cy = Math.min(1 - s / 2, Math.max(s / 2, cy));
    state.window = [cx - s / 2, cy - s / 2, cx + s / 2, cy + s / 2];
    dirty.precompute = true;
    dirty.frame = true;
  }
  // the full frame's (u, v) under the mouse
  function canvasUV(ev) {
    const r = canvas.getBoundingClientRect();
    const fx = (ev.clientX - r.left) / r.width, fy = (ev.clientY - r.top) / r.height;
    const w = state.window;
    return [w[0] + fx * (w[2] - w[0]), w[1] + fy * (w[3] - w[1])];
  }
  // a ball anchored where the camera ray through (u, v) meets the water plane; false if not
  // water (the newest MAX_BALLS are kept)
  function addBall(u, v, radius, color) {
    const ix = Math.min(W - 1, Math.max(0, Math.floor(u * W))), iy = Math.min(H - 1, Math.max(0, Math.floor(v * H)));
    if (!SW_VIEWER.isWater(app.pipeline.mask()[iy * W + ix])) return false;
    const at = SW_VIEWER.camera(state.params, app.aspect).waterPoint(u, v);
    if (!at) return false;
    state.balls.push({ u, v, x: at[0], z: at[1], radius: radius ?? state.ball.radius, color: color ?? state.ball.color });
    if (state.balls.length > SW_VIEWER.MAX_BALLS) state.balls.shift();
    dirty.frame = true;
    return true;
  }
  // the photo pixel under the mouse, in the scene photo's own pixels (what --water X,Y takes)
  function photoPixel(u, v) {
    const pw = app.data.photo_width || W, ph = app.data.photo_height || H;
    return [Math.min(pw - 1, Math.max(0, Math.floor(u * pw))), Math.min(ph - 1, Math.max(0, Math.floor(v * ph)))];
  }
  function showPhotoPixel(ev) {
    const [x, y] = photoPixel(...canvasUV(ev));
    const out = document.getElementById("photo-xy");
    if (out) out.textContent = `photo pixel ${x},${y}`;
  }
  function bind() {
    let drag = null;
    canvas.addEventListener("mousedown", (e) => { drag = { x: e.clientX, y: e.clientY, w: state.window.slice(), moved: false }; });
    window.addEventListener("mousemove", (e) => {
      if (e.target === canvas) showPhotoPixel(e);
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
        if (!addBall(u, v)) app.controls.status("a ball goes on the water: click inside the mask");
      }
      drag = null;
    });
    window.addEventListener("keydown", (e) => {
      if (e.code === "Space" && e.target === document.body) { e.preventDefault(); app.controls.setPlaying(!state.playing); }
    });
    canvas.addEventListener("webglcontextlost", (e) => { e.preventDefault(); SW_VIEWER.fail("The GPU context was lost; reload the page."); });
    canvas.addEventListener("wheel", (e) => {
      e.preventDefault();
      const [u, v] = canvasUV(e);
      const k = e.deltaY > 0 ? SW_VIEWER.ZOOM_STEP : 1 / SW_VIEWER.ZOOM_STEP;
      const w = state.window;
      setWindow([u + (w[0] - u) * k, v + (w[1] - v) * k, u + (w[2] - u) * k, v + (w[3] - v) * k]);
    }, { passive: false });
  }
  return { bind, setWindow, addBall, photoPixel };
};
