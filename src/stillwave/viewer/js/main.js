/* The viewer's wiring: the page model, the canvas and its context, the GPU pipeline, the panel's
 * controls, the canvas input, the animation loop and window.SW. Runs last. */
"use strict";
(function () {
  const app = SW_VIEWER.model(JSON.parse(document.getElementById("sw-data").textContent),
    new URLSearchParams(location.search));
  const ctx = SW_VIEWER.openContext(app);
  if (!ctx) return;
  Object.assign(app, ctx);
  app.pipeline = SW_VIEWER.pipeline(app);
  app.controls = SW_VIEWER.controls(app);
  app.input = SW_VIEWER.input(app);
  app.edge = SW_VIEWER.maskEdge(app);
  const { state, dirty, settings, pipeline, gl } = app;

  let last = null;
  function tick(now) {
    if (last !== null && state.playing) {
      state.time = (state.time + (now - last) / 1000 * state.speed) % settings.loop_seconds;
      dirty.frame = true;
    }
    last = now;
    if (dirty.frame || dirty.spectrum) pipeline.renderFrame();
    app.edge.draw();
    if (state.frames % 15 === 0) app.controls.setClock();
    requestAnimationFrame(tick);
  }

  const ready = (async () => {
    await pipeline.load();
    app.controls.build();
    app.input.bind();
    // the scene's balls (scene.json, as `stillwave render` draws them)
    for (const b of app.data.balls || []) {
      if (!app.input.addBall(b.u, b.v, b.radius, b.color)) console.warn(`ball at ${b.u}, ${b.v} is not on the water`);
    }
    pipeline.renderFrame();
    app.edge.set(app.qs.get("edge") === "1");
    requestAnimationFrame(tick);
    const err = gl.getError();
    if (err) console.error(`WebGL error 0x${err.toString(16)} after the first frame`);
    return { width: app.outW, height: app.outH, floatLinear: app.floatLinear };
  })();
  ready.catch((e) => SW_VIEWER.fail(String(e && e.message || e)));

  window.SW = SW_VIEWER.api(app, ready);
})();
