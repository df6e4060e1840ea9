/* The page's API for the tests and the benchmark (window.SW): load state, parameters, time,
 * modes, view window, balls, time-lapse, synchronised frames with their timings, and readbacks
 * (the frame's RGB bytes, the decoded mask and boundary map) as base64. */
"use strict";
SW_VIEWER.api = function (app, ready) {
  const { state, dirty, specs, settings, pipeline, controls, input } = app;
  const { renderFrame, timings } = pipeline;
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
  return {
    ready, state, specs, settings,
    setParams: controls.setParams, getParams: () => ({ ...state.params }), exportJSON: controls.exportJSON,
    screenshotDataURL: controls.screenshotDataURL,
    setTime: (t) => { state.time = t; dirty.frame = true; },
    pause: () => controls.setPlaying(false),
    play: () => controls.setPlaying(true),
    setMode: controls.setMode,
    setGeometry: controls.setGeometry,
    setWindow: input.setWindow, addBall: input.addBall, clearBalls: controls.clearBalls, setTimelapse: controls.setTimelapse,
    renderAt: (t) => { state.time = t; renderFrame(true); return { ...timings }; },
    readPixels: () => SW_VIEWER.b64(pipeline.readPixels()), timeFrames, timings, glError: () => app.gl.getError(),
    // the one-off cost of a view change: the collision precompute, synchronised (ms)
    measurePrecompute: () => { dirty.precompute = true; renderFrame(true); return timings.precompute; },
    // the mask-edge overlay: on / off, and what it shows (1 byte per canvas pixel) or would show
    setMaskEdge: (on) => app.edge.set(on),
    maskEdgePixels: () => SW_VIEWER.b64(app.edge.pixels()),
    maskEdgeExpected: (win) => SW_VIEWER.b64(app.edge.edgeMap(win || state.window)),
    photoPixel: input.photoPixel,
    maskAndBoundary: () => ({ mask: SW_VIEWER.b64(pipeline.mask()), boundary: SW_VIEWER.b64(new Uint8Array(pipeline.boundary().buffer)) }),
  };
};
