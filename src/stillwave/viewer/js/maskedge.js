/* The mask's edge over the frame: where the water mask ends, drawn as a 1-pixel
 * outline on a 2D canvas stacked on the WebGL one (same size, no pointer events), so a user
 * sees where the segmentation is wrong and can fix it with `stillwave segment DIR --water X,Y
 * --land X,Y` (the photo pixel under the mouse is shown beside the toggle). Off by default;
 * the panel's "mask edge" box or URL edge=1 turns it on. The frame itself (screenshots,
 * readPixels) never contains it.
 *
 * An edge pixel is a canvas pixel on the water (SW_VIEWER.isWater of the decoded mask at the photo
 * pixel nearest its centre, for the current view window) with a 4-neighbour that is not; the
 * photo's border is no edge. Redrawn only when the window or the toggle changes. */
"use strict";
SW_VIEWER.EDGE_RGBA = [255, 232, 0, 255];

SW_VIEWER.maskEdge = function (app) {
  const { state, W, H, outW, outH } = app;
  const canvas = document.getElementById("edge");
  canvas.width = outW;
  canvas.height = outH;
  canvas.style.width = app.canvas.style.width;
  const ctx = canvas.getContext("2d");
  let drawn = null;

  // (outW * outH) bytes, 1 on the edge, for a view window (x0, y0, x1, y1) of the full frame
  function edgeMap(win) {
    const mask = app.pipeline.mask();
    const [x0, y0, x1, y1] = win;
    const col = new Int32Array(outW), row = new Int32Array(outH);
    for (let i = 0; i < outW; i++) col[i] = Math.min(W - 1, Math.max(0, Math.floor((x0 + (i + 0.5) / outW * (x1 - x0)) * W)));
    for (let j = 0; j < outH; j++) row[j] = Math.min(H - 1, Math.max(0, Math.floor((y0 + (j + 0.5) / outH * (y1 - y0)) * H)));
    const wet = new Uint8Array(outW * outH);
    for (let j = 0; j < outH; j++) {
      const r = row[j] * W;
      for (let i = 0; i < outW; i++) wet[j * outW + i] = SW_VIEWER.isWater(mask[r + col[i]]) ? 1 : 0;
    }
    const edge = new Uint8Array(outW * outH);
    for (let j = 0; j < outH; j++) {
      for (let i = 0; i < outW; i++) {
        const k = j * outW + i;
        if (!wet[k]) continue;
        if ((i > 0 && !wet[k - 1]) || (i < outW - 1 && !wet[k + 1]) || (j > 0 && !wet[k - outW]) || (j < outH - 1 && !wet[k + outW])) edge[k] = 1;
      }
    }
    return edge;
  }

  // (re)draw if the window or the toggle changed since the last call; cheap otherwise
  function draw() {
    canvas.style.display = state.maskEdge ? "block" : "none";
    if (!state.maskEdge) return;
    const key = state.window.join(",");
    if (key === drawn) return;
    const e = edgeMap(state.window);
    const img = ctx.createImageData(outW, outH);
    const c = SW_VIEWER.EDGE_RGBA;
    for (let k = 0; k < e.length; k++) {
      if (e[k]) img.data.set(c, 4 * k);
    }
    ctx.putImageData(img, 0, 0);
    drawn = key;
  }

  function set(on) {
    state.maskEdge = !!on;
    const box = document.getElementById("mask-edge");
    if (box) box.checked = state.maskEdge;
    draw();
  }

  // the overlay as drawn: 1 where its alpha is set (for the tests)
  function pixels() {
    const d = ctx.getImageData(0, 0, outW, outH).data;
    const out = new Uint8Array(outW * outH);
    for (let k = 0; k < out.length; k++) out[k] = d[4 * k + 3] ? 1 : 0;
    return out;
  }

  return { draw, set, edgeMap, pixels };
};
