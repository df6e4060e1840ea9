/* The camera on the JS side (the shader side is glsl/camera.glsl.js; both follow
 * stillwave.render.camera, docs/RENDERER.md "Conventions"): world y up, water plane y = 0, camera
 * at (0, height, 0), its forward axis `angle` degrees up from straight down; the photo fills the
 * frame; normalised image coordinates u right, v down. The one JS implementation: the shader
 * uniforms and the ball placement both use it. */
"use strict";
SW_VIEWER.camera = function (p, aspect) {
  const a = p.angle * Math.PI / 180;
  const f = [0, -Math.cos(a), Math.sin(a)], u = [0, Math.sin(a), Math.cos(a)];
  // right = normalize(f x (0, 1, 0)), as three.js's lookAt and stillwave.render.camera
  const rr = [-f[2], 0, f[0]];
  const n = Math.hypot(rr[0], rr[2]);
  const r = [rr[0] / n, 0, rr[2] / n];
  const tanHalf = Math.tan(p.fov * Math.PI / 360);
  // the (unnormalised) ray direction through image point (x, y) of the full frame
  function ray(x, y) {
    const sx = (2 * x - 1) * tanHalf * aspect, sy = (1 - 2 * y) * tanHalf;
    return [0, 1, 2].map((k) => f[k] + sx * r[k] + sy * u[k]);
  }
  // where that ray meets the water plane y = 0: [x, z], or null at / above the horizon
  function waterPoint(x, y) {
    const d = ray(x, y);
    if (d[1] >= -1e-4) return null;
    const t = p.height / -d[1];
    return [t * d[0], t * d[2]];
  }
  return { height: p.height, tanHalf, aspect, f, u, r, ray, waterPoint };
};
